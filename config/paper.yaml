# The paper's method as published (Hsu & Srinivasan, eq. 8): the NMPC follows the APF path
# with a trapezoid speed profile and the eq. 8 weights, on the raw odometry. A named
# configuration for comparison; config/mission.yaml is the project's default (the
# fuel-optimal reference), which measures better (README, "Fuel").
#   make mission PARAMS=config/paper.yaml
chaser_sim:
  ros__parameters:
    mode: lockstep
    model: double_integrator
    dt: 0.1
    a_max: 0.2
    lockstep_timeout_s: 5.0
    command_timeout_s: 0.5
    max_sim_time_s: 900.0
    frame_id: map
    child_frame_id: chaser

debris_queue:
  ros__parameters:
    ordering: polygon         # paper Algorithm 1

apf_planner:
  ros__parameters:
    capture_radius_m: 0.1
    capture_speed_mps: 0.05
    odom_reliability: reliable
    apf:
      step_size: 0.01           # paper
      max_steps: 400            # paper
      leg_max_steps: 2000
      influence_distance: 1.0   # m, paper
      repulsion_gain: 1.0       # alpha
      goal_tolerance: 0.02
      max_step_length: 0.1
      safety_margin: 0.1
      goal_scaled_repulsion: true
      escape: graph

nmpc_controller:
  ros__parameters:
    frame_id: map
    reference: path           # the paper: follow the planned path
    v_cruise_mps: 0.4
    a_ref_mps2: 0.08
    estimator: none           # the paper: the odometry as it is
    sync_with_planner: true
    sync_timeout_s: 5.0
    odom_reliability: reliable
    nmpc:
      horizon: 20             # paper
      dt: 0.1                 # s, paper
      a_max: 0.2
      w_track: 1.0            # paper eq. 8
      w_velocity: 1.0
      w_terminal: 5.0
      ctrl_effort_weight: 1.0   # lambda_1, paper eq. 8
      smoothness_weight: 10.0   # lambda_2, paper eq. 8
      keepout_margin: 0.1
      max_obstacles: 8
      solver: sqp_daqp
      rti: true

recorder:
  ros__parameters:
    compression: zstd
