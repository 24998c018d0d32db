# LEO proximity-operations mission on the flight-grade plant (with config/leo_world.yaml): the
# same mission as config/leo_mission.yaml (same planner, NMPC predicting with
# Clohessy-Wiltshire at 450 km), but the simulator is Basilisk (chaser_sim model basilisk):
# target (the LVLH origin) and chaser as two spacecraft around the Earth, point-mass gravity
# plus J2, drag in an exponential atmosphere co-rotating with the Earth (the chaser's ballistic
# coefficient half the target's), the command a constant LVLH force over each control period.
#   make mission WORLD=config/leo_world.yaml PARAMS=config/leo_basilisk.yaml
# The NMPC's model error is now the real one: nonlinear relative motion at hundreds of metres,
# J2 (differential gravity and the rotation of the orbit plane), differential drag.
# Planner and NMPC tuning as in config/leo_mission.yaml (see its note on the 30x scale).
chaser_sim:
  ros__parameters:
    mode: lockstep
    model: basilisk           # the orbit below (chaser_sim/orbit.py); no mean_motion_radps
    dt: 2.0                   # s, integration step (= NMPC control period); n dt = 2.2e-3 rad
    a_max: 0.02               # m/s^2 per axis: e.g. 10 N thrusters on a 500 kg chaser
    lockstep_timeout_s: 30.0  # s wall: above the ~3 s trajectory solve of a leg on a loaded
                              # machine (a time-out steps on: the run is no longer repeatable)
    command_timeout_s: 3.0    # s sim: commands older than 1.5 steps are not applied
    max_sim_time_s: 20000.0   # s sim (about 3.6 orbits)
    orbit:                    # the target's orbit: circular at 450 km, ISS-like inclination
      altitude_m: 450000.0    # m, a = R_E + 450 km (period 93.6 min, as the NMPC's n)
      eccentricity: 0.0
      inclination_deg: 51.6
      raan_deg: 0.0
      arg_perigee_deg: 0.0
      true_anomaly_deg: 0.0
      j2: 1.08262668e-3       # Earth's J2 (0 = point mass)
      drag: true              # exponential atmosphere, 450 km mean solar activity (Vallado)
      density_kgpm3: 1.585e-12
      density_altitude_m: 450000.0
      scale_height_m: 60828.0
      target_ballistic_coefficient_kgpm2: 100.0   # m / (C_D A): a large, dense debris
      chaser_ballistic_coefficient_kgpm2: 50.0    # the chaser feels twice the drag
      integration_step_s: 1.0   # s, Basilisk RK4 step (2 per control period)
    frame_id: lvlh
    child_frame_id: chaser

debris_queue:
  ros__parameters:
    ordering: tsp             # 3D targets: the polygon method (Algorithm 1) is 2D only

apf_planner:
  ros__parameters:
    capture_radius_m: 1.0     # m, within reach of a capture mechanism (arm, net) ...
    capture_speed_mps: 0.02   # m/s, ... at a relative speed below this (docking-like)
    odom_reliability: reliable
    apf:
      step_size: 0.01           # paper (dimensionless)
      max_steps: 400            # paper (plan_paper)
      leg_max_steps: 5000
      influence_distance: 30.0  # m (default 1 m x 30)
      repulsion_gain: 810000.0  # m^4, alpha (default 1 x 30^4)
      goal_tolerance: 0.5       # m
      max_step_length: 3.0      # m
      safety_margin: 3.0        # m clearance from every keep-out sphere
      goal_scaled_repulsion: true
      goal_scaling_length: 30.0   # m
      stall_distance: 0.15      # m
      thin_distance: 0.03       # m
      escape: graph

nmpc_controller:
  ros__parameters:
    frame_id: lvlh
    reference: fuel_optimal   # minimum-fuel trajectory per leg (CW model), with feed-forward
    v_cruise_mps: 0.15        # m/s, proximity-operations speed at 100 m ranges
    a_ref_mps2: 0.005         # m/s^2, reference acceleration/braking (a quarter of a_max:
                              # leaves room for the CW terms, ~1e-3 m/s^2 here)
    sync_with_planner: true
    sync_timeout_s: 5.0       # s wall
    odom_reliability: reliable
    # s of node time (sim time here): brake on dead reckoning after this long without
    # odometry. It must exceed the 2 s step: /clock ticks 2 s ahead just before each
    # odometry sample, and a brake command would then answer the simulator instead of the NMPC
    odom_timeout_s: 10.0
    estimator: kalman
    kalman:
      position_sigma_m: 0.05    # m, relative navigation noise per axis
      velocity_sigma_mps: 0.001 # m/s
      accel_sigma_mps2: 0.0002  # m/s^2, unmodelled (J2, drag differences)
    trajectory:
      accel_fraction: 0.8
      keepout_margin_m: 3.0     # m, as the planner's safety margin
      obstacle_range_m: 60.0    # m (the default world's 2 m x 30)
      scp_iterations: 3
      replan_error_m: 5.0       # m
    nmpc:
      model: clohessy_wiltshire   # prediction model; double_integrator = model mismatch
      mean_motion: 0.0011189625420927217   # rad/s, n of the circular 450 km orbit
      horizon: 20             # paper's N: 40 s ahead, 6 m at cruise speed
      dt: 2.0                 # s, = the simulator's step
      a_max: 0.02             # m/s^2 per axis, = the plant's
      w_track: 1.0
      w_velocity: 1.0
      w_terminal: 5.0
      # accelerations are 10x smaller than in the default world: the effort weights are
      # 1e4 (not 1 and 10) to weigh them against metre-scale tracking errors
      ctrl_effort_weight: 10000.0   # lambda_1
      smoothness_weight: 10000.0    # lambda_2
      keepout_margin: 2.0       # m
      max_obstacles: 8
      solver: sqp_daqp

recorder:
  ros__parameters:
    compression: zstd
