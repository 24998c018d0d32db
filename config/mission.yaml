# Parameters of the default mission (node_name: ros__parameters: form, as `ros2 run ...
# --ros-args --params-file config/mission.yaml` reads it). The launcher adds what it derives
# from the world file (dim, world_file, the simulator's initial state, use_sim_time).
chaser_sim:
  ros__parameters:
    mode: lockstep            # lockstep | realtime
    model: double_integrator
    dt: 0.1                   # s, integration step (= NMPC control period)
    a_max: 0.2                # m/s^2 per axis, thruster saturation of the plant
    lockstep_timeout_s: 5.0   # s wall: step anyway if no command answered the odometry
    command_timeout_s: 0.5    # s sim: older commands are not applied (thrusters off)
    max_sim_time_s: 900.0     # s sim: the simulator stops here (0 = no limit)
    frame_id: map
    child_frame_id: chaser

debris_queue:
  ros__parameters:
    ordering: polygon         # paper Algorithm 1

apf_planner:
  ros__parameters:
    capture_radius_m: 0.1     # m, a target is visited inside this radius ...
    capture_speed_mps: 0.05   # m/s, ... at a speed below this
    odom_reliability: reliable
    apf:
      step_size: 0.01           # paper
      max_steps: 400            # paper (plan_paper); plan_leg uses leg_max_steps
      leg_max_steps: 2000
      influence_distance: 1.0   # m, paper
      repulsion_gain: 1.0       # alpha
      goal_tolerance: 0.02      # m
      max_step_length: 0.1      # m
      safety_margin: 0.1        # m clearance from every sphere surface
      goal_scaled_repulsion: true
      escape: graph             # none (paper) | graph (visibility-graph subgoals)

nmpc_controller:
  ros__parameters:
    frame_id: map
    reference: fuel_optimal   # minimum-fuel trajectory per leg, tracked with feed-forward
    v_cruise_mps: 0.4         # m/s: with a_ref_mps2, sets each leg's duration (time law)
    a_ref_mps2: 0.08          # m/s^2
    estimator: kalman         # the odometry filtered on the prediction model
    kalman:
      position_sigma_m: 0.005   # m, navigation noise per axis
      velocity_sigma_mps: 0.001 # m/s
      accel_sigma_mps2: 0.002   # m/s^2, unmodelled acceleration
    trajectory:
      accel_fraction: 0.8       # of a_max for the trajectory (the rest for feedback)
      keepout_margin_m: 0.1     # m from every sphere surface
      obstacle_range_m: 2.0     # m, spheres this close to the leg enter its keep-out
      scp_iterations: 3
      replan_error_m: 0.3       # m, solve again from the current state beyond this error
    sync_with_planner: true   # lockstep: wait for the planner's answer to each odometry
    sync_timeout_s: 5.0       # s wall
    odom_reliability: reliable
    nmpc:
      horizon: 20             # paper
      dt: 0.1                 # s, paper
      a_max: 0.2              # m/s^2 per axis
      w_track: 1.0            # paper eq. 8
      w_velocity: 1.0
      w_terminal: 5.0
      ctrl_effort_weight: 10.0  # on the deviation from the trajectory's feed-forward
      smoothness_weight: 0.0    # (the paper's eq. 8: 1 and 10, config/paper.yaml)
      keepout_margin: 0.1       # m
      max_obstacles: 8
      solver: sqp_daqp        # condensed QP, DAQP hot start (make bench-nmpc)
      rti_kernel: compiled    # the arithmetic around DAQP in C (numpy: the same in NumPy)
      rti: true               # one SQP step per control period (real-time iteration)

recorder:
  ros__parameters:
    compression: zstd

live_view:                    # only with `make mission VIEW=1` / `mission --view` (debris_viz)
  ros__parameters:
    port: 8765                # Foxglove: Open connection -> ws://localhost:8765
    scene_rate_hz: 10.0       # Hz wall, at most this often per channel
    trail_spacing_m: 0.05     # m between the flown trail's points
