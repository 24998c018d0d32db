"""Physical ranges of the inputs that have no other bound: world coordinates, radii, speeds.

Every number a user gives is range-checked at validation, so that no node can overflow or
lose its precision on an absurd but finite value (a world at 1e300 m). The bounds:

* positions: ``|x_i| <= MAX_COORDINATE_M`` = 1e5 m (100 km from the world frame's origin, far
  beyond a proximity-operations field). float64 resolves 1.5e-11 m there, eight orders below
  the smallest length the mission uses (``MIN_SEPARATION_M`` = 1 mm), and squared distances
  (<= 1.2e11 m^2) stay exact to far below 1 mm^2; it is also the default odometry
  plausibility limit (``debris_core.odometry.OdometryInput.max_position_m``).
* radii: ``MIN_RADIUS_M`` = 1 mm (the separation below which two points are one) to
  ``MAX_RADIUS_M`` = 1e5 m.
* speeds: ``|v_i| <= MAX_SPEED_MPS`` = 1e4 m/s (above orbital speed: a relative speed beyond
  it is not a rendezvous).

Times, gains and tuning lengths are bounded by each parameter's ``range``
(:func:`debris_core.config.setting`, shown by ``ros2 param describe``). No ROS here.
"""
from __future__ import annotations

MIN_SEPARATION_M = 1e-3   # m, two points closer than this are one (targets, the dock)
MAX_COORDINATE_M = 1.0e5  # m, |x_i| of every position of a world or an initial state
MIN_RADIUS_M = 1e-3       # m, smallest sphere radius
MAX_RADIUS_M = 1.0e5      # m, largest sphere radius
MAX_SPEED_MPS = 1.0e4     # m/s, |v_i| of an initial velocity
