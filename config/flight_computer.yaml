# Parameters of flight-computer runs: the graph with NO simulator (node_name: ros__parameters:
# form). Used by `mission --no-sim --fc-params config/flight_computer.yaml` and by each node
# started by hand: `ros2 run nmpc_controller nmpc_node --ros-args --params-file
# config/flight_computer.yaml -r /chaser/odom:=/fc/nav/odom -r /chaser/accel_cmd:=...`
# (README, "Flying with a flight computer"). There is no chaser_sim section: the flight
# computer owns the vehicle state. use_sim_time is not set here: the launcher sets it
# (--wall-time: false, the default without the simulator; --sim-time: true, when the flight
# computer publishes /clock); by hand, add `-p use_sim_time:=true` only if /clock exists.
# Every node rejects parameters it does not declare (typo protection).

debris_queue:
  ros__parameters:
    ordering: polygon         # paper Algorithm 1
    # world_file: set by the launcher (by hand: -p world_file:=config/default_world.yaml)

apf_planner:
  ros__parameters:
    capture_radius_m: 0.1     # m, a target is visited inside this radius ...
    capture_speed_mps: 0.05   # m/s, ... at a speed below this (noisy navigation included)
    odom_reliability: best_effort  # hears best-effort and reliable odometry publishers
    max_position_m: 1000.0    # m, |p_i| above this is absurd odometry (field is 10 m)
    max_speed_mps: 5.0        # m/s, |v| above this is absurd (cruise 0.4 m/s, a_max 0.2 m/s^2)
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
    frame_id: map             # frame of the commands: must be the flight computer's nav frame
    reference: fuel_optimal   # minimum-fuel trajectory per leg, tracked with feed-forward
    v_cruise_mps: 0.4         # m/s: with a_ref_mps2, sets each leg's duration (time law)
    a_ref_mps2: 0.08          # m/s^2
    estimator: kalman         # the odometry filtered on the prediction model
    kalman:
      position_sigma_m: 0.005   # m, the navigation filter's position noise per axis
      velocity_sigma_mps: 0.002 # m/s
      accel_sigma_mps2: 0.002   # m/s^2, unmodelled acceleration
    trajectory:
      accel_fraction: 0.8       # of a_max for the trajectory (the rest for feedback)
      keepout_margin_m: 0.1     # m from every sphere surface
      obstacle_range_m: 2.0     # m, spheres this close to the leg enter its keep-out
      scp_iterations: 3
      replan_error_m: 0.3       # m, solve again from the current state beyond this error
    sync_with_planner: false  # free running: one step per control period of odometry time
    await_consumers: false    # the commands' consumer is the flight computer, not chaser_sim
    sync_timeout_s: 5.0       # s wall: after this without a planner status, keep the last leg
    odom_reliability: best_effort  # hears best-effort and reliable odometry publishers
    odom_timeout_s: 0.5       # s: older odometry -> brake, then hold zero thrust
    delay_compensation_max_s: 0.5  # s: odometry this late is predicted to now (last command held)
    max_position_m: 1000.0    # m, as the planner
    max_speed_mps: 5.0        # m/s, as the planner
    nmpc:
      horizon: 20             # paper
      dt: 0.1                 # s, paper: control period
      a_max: 0.2              # m/s^2 per axis: the flight computer's thruster saturation
      w_track: 1.0            # paper eq. 8
      w_velocity: 1.0
      w_terminal: 5.0
      ctrl_effort_weight: 10.0  # on the deviation from the trajectory's feed-forward
      smoothness_weight: 0.0
      keepout_margin: 0.1       # m
      max_obstacles: 8
      solver: sqp_daqp

recorder:
  ros__parameters:
    compression: zstd
