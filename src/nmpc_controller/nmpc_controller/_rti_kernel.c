/*
 * The per-period arithmetic of the DAQP real-time iteration (nmpc_controller.daqp_rti), compiled.
 *
 * Four functions on float64 buffers (NumPy arrays, C-contiguous), the same arithmetic as the
 * NumPy path of daqp_rti and the solver (results equal to rounding):
 *
 *   guess_positions(n, dim, n_var, x0, guess, pos_state, pos_control, pos, offset)
 *       offset[k] = G_k w0 and pos[k] = Phi_k x0 + G_k w0, k = 0..N-1 (m, map frame)
 *   keepout_rows(n, dim, n_obs, n_var, pos, offset, centers, radii, rows_y, eps, rows, lower)
 *       per stage k and slot j: the unit normal n_kj from the centre to the guess, the row
 *       [n_kj, 1]' rows_y[k] of the least-distance problem and its lower bound
 *       n_kj' G_k w0 - sqrt(|p_k - c_j|^2 + eps) + r_j
 *   fill_slots(n_obs, dim, n_all, centers, radii, chosen, margin, dummy_offset, x0, slot_c,
 *              slot_r)
 *       the OCP's obstacle slots: the chosen spheres with inflated radii, far-away dummies of
 *       radius 0 in the unused slots
 *   plan(n, dim, stride, u_col, a_max, n_x, sol, phi, gamma, x0, u_plan, x_plan) -> max slack
 *       the commands of the solution clipped to the box, the states they give and the
 *       largest keep-out slack (>= 0)
 *
 * Sizes are checked against the buffers (ValueError naming the argument); nothing is allocated.
 * The Python side (nmpc_controller.daqp_rti) owns every array.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#define MAX_BUFFERS 12

typedef struct {
    Py_buffer views[MAX_BUFFERS];
    int count;
} Buffers;

static void release_all(Buffers *b)
{
    for (int i = 0; i < b->count; ++i) {
        PyBuffer_Release(&b->views[i]);
    }
    b->count = 0;
}

/* The float64 data of obj, which must hold exactly `length` C-contiguous doubles. */
static double *get_doubles(Buffers *b, PyObject *obj, const char *name, Py_ssize_t length,
                           int writable)
{
    Py_buffer *view = &b->views[b->count];
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) != 0) {
        PyErr_Clear();
        PyErr_Format(PyExc_ValueError, "%s must be a C-contiguous%s float64 array", name,
                     writable ? " writable" : "");
        return NULL;
    }
    b->count++;
    if (view->itemsize != (Py_ssize_t)sizeof(double) || view->format == NULL
        || strcmp(view->format, "d") != 0) {
        PyErr_Format(PyExc_ValueError, "%s must be a float64 array", name);
        return NULL;
    }
    if (view->len != length * (Py_ssize_t)sizeof(double)) {
        PyErr_Format(PyExc_ValueError, "%s must hold %zd values, got %zd", name, length,
                     view->len / (Py_ssize_t)sizeof(double));
        return NULL;
    }
    return (double *)view->buf;
}

static int check_sizes(Py_ssize_t n, Py_ssize_t dim, Py_ssize_t n_other)
{
    if (n < 1 || dim < 1 || n_other < 1) {
        PyErr_SetString(PyExc_ValueError, "sizes must be >= 1");
        return -1;
    }
    return 0;
}

static PyObject *guess_positions(PyObject *self, PyObject *args)
{
    Py_ssize_t n, dim, n_var;
    PyObject *o_x0, *o_guess, *o_phi, *o_g, *o_pos, *o_off;
    (void)self;
    if (!PyArg_ParseTuple(args, "nnnOOOOOO", &n, &dim, &n_var, &o_x0, &o_guess, &o_phi, &o_g,
                          &o_pos, &o_off)) {
        return NULL;
    }
    if (check_sizes(n, dim, n_var) < 0) {
        return NULL;
    }
    const Py_ssize_t n_x = 2 * dim;
    Buffers b = {.count = 0};
    const double *x0 = get_doubles(&b, o_x0, "x0", n_x, 0);
    const double *w = x0 ? get_doubles(&b, o_guess, "guess", n_var, 0) : NULL;
    const double *phi = w ? get_doubles(&b, o_phi, "pos_state", n * dim * n_x, 0) : NULL;
    const double *g = phi ? get_doubles(&b, o_g, "pos_control", n * dim * n_var, 0) : NULL;
    double *pos = g ? get_doubles(&b, o_pos, "pos", n * dim, 1) : NULL;
    double *off = pos ? get_doubles(&b, o_off, "offset", n * dim, 1) : NULL;
    if (off == NULL) {
        release_all(&b);
        return NULL;
    }
    for (Py_ssize_t r = 0; r < n * dim; ++r) {  /* one row of Phi and G per (k, axis) */
        const double *g_row = g + r * n_var;
        const double *phi_row = phi + r * n_x;
        double acc = 0.0;
        for (Py_ssize_t c = 0; c < n_var; ++c) {
            acc += g_row[c] * w[c];
        }
        double p = 0.0;
        for (Py_ssize_t c = 0; c < n_x; ++c) {
            p += phi_row[c] * x0[c];
        }
        off[r] = acc;
        pos[r] = p + acc;
    }
    release_all(&b);
    Py_RETURN_NONE;
}

static PyObject *keepout_rows(PyObject *self, PyObject *args)
{
    Py_ssize_t n, dim, n_obs, n_var;
    double eps;
    PyObject *o_pos, *o_off, *o_c, *o_r, *o_rows_y, *o_rows, *o_lower;
    (void)self;
    if (!PyArg_ParseTuple(args, "nnnnOOOOOdOO", &n, &dim, &n_obs, &n_var, &o_pos, &o_off, &o_c,
                          &o_r, &o_rows_y, &eps, &o_rows, &o_lower)) {
        return NULL;
    }
    if (check_sizes(n, dim, n_obs) < 0 || check_sizes(n, dim, n_var) < 0) {
        return NULL;
    }
    if (dim != 2 && dim != 3) {
        PyErr_SetString(PyExc_ValueError, "dim must be 2 or 3");
        return NULL;
    }
    Buffers b = {.count = 0};
    const double *pos = get_doubles(&b, o_pos, "pos", n * dim, 0);
    const double *off = pos ? get_doubles(&b, o_off, "offset", n * dim, 0) : NULL;
    const double *cen = off ? get_doubles(&b, o_c, "centers", n_obs * dim, 0) : NULL;
    const double *rad = cen ? get_doubles(&b, o_r, "radii", n_obs, 0) : NULL;
    const double *rows_y = rad ? get_doubles(&b, o_rows_y, "rows_y", n * (dim + 1) * n_var, 0)
                               : NULL;
    double *rows = rows_y ? get_doubles(&b, o_rows, "rows", n * n_obs * n_var, 1) : NULL;
    double *lower = rows ? get_doubles(&b, o_lower, "lower", n * n_obs, 1) : NULL;
    if (lower == NULL) {
        release_all(&b);
        return NULL;
    }
    for (Py_ssize_t k = 0; k < n; ++k) {
        const double *p = pos + k * dim;
        const double *o = off + k * dim;
        const double *stage = rows_y + k * (dim + 1) * n_var;  /* [G_k R^-1; (R^-1)_sigma] */
        const double *restrict slack_row = stage + dim * n_var;
        for (Py_ssize_t j = 0; j < n_obs; ++j) {
            double normal[3] = {0.0, 0.0, 0.0};
            double dist2 = 0.0;
            for (Py_ssize_t i = 0; i < dim; ++i) {
                normal[i] = p[i] - cen[j * dim + i];
                dist2 += normal[i] * normal[i];
            }
            const double dist = sqrt(dist2 + eps);
            double low = 0.0;
            for (Py_ssize_t i = 0; i < dim; ++i) {
                normal[i] /= dist;
                low += normal[i] * o[i];
            }
            lower[k * n_obs + j] = (low - dist) + rad[j];
            double *restrict row = rows + (k * n_obs + j) * n_var;
            if (dim == 2) {  /* one pass over contiguous rows (vectorised) */
                const double n0 = normal[0], n1 = normal[1];
                const double *restrict s0 = stage, *restrict s1 = stage + n_var;
                for (Py_ssize_t c = 0; c < n_var; ++c) {
                    row[c] = n0 * s0[c] + n1 * s1[c] + slack_row[c];
                }
            } else {
                const double n0 = normal[0], n1 = normal[1], n2 = normal[2];
                const double *restrict s0 = stage, *restrict s1 = stage + n_var;
                const double *restrict s2 = stage + 2 * n_var;
                for (Py_ssize_t c = 0; c < n_var; ++c) {
                    row[c] = n0 * s0[c] + n1 * s1[c] + n2 * s2[c] + slack_row[c];
                }
            }
        }
    }
    release_all(&b);
    Py_RETURN_NONE;
}

static PyObject *fill_slots(PyObject *self, PyObject *args)
{
    Py_ssize_t n_obs, dim, n_all;
    double margin, dummy_offset;
    PyObject *o_c, *o_r, *o_chosen, *o_x0, *o_slot_c, *o_slot_r;
    (void)self;
    if (!PyArg_ParseTuple(args, "nnnOOOddOOO", &n_obs, &dim, &n_all, &o_c, &o_r, &o_chosen,
                          &margin, &dummy_offset, &o_x0, &o_slot_c, &o_slot_r)) {
        return NULL;
    }
    if (check_sizes(n_obs, dim, 1) < 0 || n_all < 0) {
        return NULL;
    }
    Buffers b = {.count = 0};
    Py_buffer *idx_view = &b.views[b.count];
    if (PyObject_GetBuffer(o_chosen, idx_view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) {
        PyErr_Clear();
        PyErr_SetString(PyExc_ValueError, "chosen must be a C-contiguous int64 array");
        return NULL;
    }
    b.count++;
    if (idx_view->itemsize != 8 || idx_view->format == NULL
        || (strcmp(idx_view->format, "l") != 0 && strcmp(idx_view->format, "q") != 0)) {
        release_all(&b);
        PyErr_SetString(PyExc_ValueError, "chosen must be an int64 array");
        return NULL;
    }
    const Py_ssize_t n_chosen = idx_view->len / 8;
    const long long *chosen = (const long long *)idx_view->buf;
    const double *cen = get_doubles(&b, o_c, "centers", n_all * dim, 0);
    const double *rad = cen ? get_doubles(&b, o_r, "radii", n_all, 0) : NULL;
    const double *x0 = rad ? get_doubles(&b, o_x0, "x0", 2 * dim, 0) : NULL;
    double *slot_c = x0 ? get_doubles(&b, o_slot_c, "slot_centers", n_obs * dim, 1) : NULL;
    double *slot_r = slot_c ? get_doubles(&b, o_slot_r, "slot_radii", n_obs, 1) : NULL;
    if (slot_r == NULL) {
        release_all(&b);
        return NULL;
    }
    if (n_chosen > n_obs) {
        release_all(&b);
        PyErr_Format(PyExc_ValueError, "chosen holds %zd spheres, more than the %zd slots",
                     n_chosen, n_obs);
        return NULL;
    }
    for (Py_ssize_t s = 0; s < n_chosen; ++s) {
        const long long j = chosen[s];
        if (j < 0 || j >= n_all) {
            release_all(&b);
            PyErr_Format(PyExc_ValueError, "chosen index %lld is outside 0..%zd", j, n_all - 1);
            return NULL;
        }
        for (Py_ssize_t i = 0; i < dim; ++i) {
            slot_c[s * dim + i] = cen[j * dim + i];
        }
        slot_r[s] = rad[j] + margin;
    }
    for (Py_ssize_t s = n_chosen; s < n_obs; ++s) {  /* far-away dummies of radius 0 */
        for (Py_ssize_t i = 0; i < dim; ++i) {
            slot_c[s * dim + i] = x0[i];
        }
        slot_c[s * dim] += dummy_offset;
        slot_r[s] = 0.0;
    }
    release_all(&b);
    Py_RETURN_NONE;
}

static PyObject *plan(PyObject *self, PyObject *args)
{
    Py_ssize_t n, dim, stride, u_col, n_x;
    double a_max;
    PyObject *o_sol, *o_phi, *o_gamma, *o_x0, *o_u, *o_x;
    (void)self;
    if (!PyArg_ParseTuple(args, "nnnndnOOOOOO", &n, &dim, &stride, &u_col, &a_max, &n_x, &o_sol,
                          &o_phi, &o_gamma, &o_x0, &o_u, &o_x)) {
        return NULL;
    }
    if (check_sizes(n, dim, n_x) < 0) {
        return NULL;
    }
    if (u_col < 0 || u_col + dim + 1 > stride) {
        PyErr_SetString(PyExc_ValueError, "u_col + dim + 1 must fit in the stage stride");
        return NULL;
    }
    const Py_ssize_t n_u = n * dim;
    const Py_ssize_t n_rows = (n + 1) * n_x;
    Buffers b = {.count = 0};
    const double *sol = get_doubles(&b, o_sol, "sol", n * stride, 0);
    const double *phi = sol ? get_doubles(&b, o_phi, "phi", n_rows * n_x, 0) : NULL;
    const double *gamma = phi ? get_doubles(&b, o_gamma, "gamma", n_rows * n_u, 0) : NULL;
    const double *x0 = gamma ? get_doubles(&b, o_x0, "x0", n_x, 0) : NULL;
    double *u = x0 ? get_doubles(&b, o_u, "u_plan", n_u, 1) : NULL;
    double *x = u ? get_doubles(&b, o_x, "x_plan", n_rows, 1) : NULL;
    if (x == NULL) {
        release_all(&b);
        return NULL;
    }
    double max_slack = 0.0;
    for (Py_ssize_t k = 0; k < n; ++k) {
        const double *stage = sol + k * stride + u_col;
        for (Py_ssize_t i = 0; i < dim; ++i) {
            const double v = stage[i];
            u[k * dim + i] = v > a_max ? a_max : (v < -a_max ? -a_max : v);
        }
        if (stage[dim] > max_slack) {
            max_slack = stage[dim];
        }
    }
    for (Py_ssize_t r = 0; r < n_rows; ++r) {  /* x = Phi x0 + Gamma vec(u) */
        double acc = 0.0;
        const double *phi_row = phi + r * n_x;
        for (Py_ssize_t c = 0; c < n_x; ++c) {
            acc += phi_row[c] * x0[c];
        }
        double acc_u = 0.0;
        const double *gamma_row = gamma + r * n_u;
        for (Py_ssize_t c = 0; c < n_u; ++c) {
            acc_u += gamma_row[c] * u[c];
        }
        x[r] = acc + acc_u;
    }
    release_all(&b);
    return PyFloat_FromDouble(max_slack);
}

static PyMethodDef methods[] = {
    {"guess_positions", guess_positions, METH_VARARGS,
     "guess_positions(n, dim, n_var, x0, guess, pos_state, pos_control, pos, offset)\n\n"
     "offset = G w0 and pos = Phi x0 + G w0 per stage, written into pos and offset (N, dim)."},
    {"keepout_rows", keepout_rows, METH_VARARGS,
     "keepout_rows(n, dim, n_obs, n_var, pos, offset, centers, radii, rows_y, eps, rows,\n"
     "             lower)\n\n"
     "The linearised keep-out rows (N, K, n_var) of the least-distance problem and their lower\n"
     "bounds (N, K), written into rows and lower."},
    {"fill_slots", fill_slots, METH_VARARGS,
     "fill_slots(n_obs, dim, n_all, centers, radii, chosen, margin, dummy_offset, x0,\n"
     "           slot_centers, slot_radii)\n\n"
     "The OCP's obstacle slots: the chosen spheres (int64 indices) with radius + margin, the\n"
     "unused slots radius 0 at dummy_offset along x from the chaser."},
    {"plan", plan, METH_VARARGS,
     "plan(n, dim, stride, u_col, a_max, n_x, sol, phi, gamma, x0, u_plan, x_plan) -> float\n\n"
     "The solution's commands clipped to the box (into u_plan), the predicted states (into\n"
     "x_plan) and the largest keep-out slack (>= 0)."},
    {NULL, NULL, 0, NULL}
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_rti_kernel",
    "Compiled per-period arithmetic of the DAQP real-time iteration (see daqp_rti).", -1, methods,
    NULL, NULL, NULL, NULL
};

PyMODINIT_FUNC PyInit__rti_kernel(void)
{
    return PyModule_Create(&module);
}
