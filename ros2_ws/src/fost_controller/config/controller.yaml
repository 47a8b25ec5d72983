# Example parameters of the FOSTFPID / FOFPID / IOSTFPID controller node
# (fost_controller/controller_node.py). Every parameter the node declares is listed here.
#
#   ros2 run fost_controller controller_node --ros-args \
#     --params-file $(ros2 pkg prefix fost_controller)/share/fost_controller/config/controller.yaml \
#     -r joint_states:=/joint_states/measured
#
# The top-level key is the node name (the controller_name of the topics /<name>/commands,
# /<name>/state); '/**' would match any node. Nested keys are ROS parameter namespaces:
# joint1: {kp: ...} is the parameter 'joint1.kp'.
# Types are strict: a double must be written with a decimal point (200.0, not 200), otherwise
# the node refuses to start ("expecting type 'DOUBLE'").
# The gains below are a hand-picked stable set (as fost_controller.core.simulator.DEFAULT_GAINS,
# which the node uses for any gain a file does not give); tuned gain files use the same layout.
fost_controller:
  ros__parameters:
    # ---- structural (read-only: set at start-up only) ----
    # Controller law: fostfpid (self-tuned, eq. 41), fofpid (alpha = 1, eq. 36) or
    # iostfpid (FOSTFPID with mu = lambda = 1, eq. 42; the mu/lambda below are then ignored).
    controller_type: fostfpid
    # Joint names: order of the command vector and of ControllerState.joints; one SISO loop
    # and one block of gains (<joint>.kp ...) each. JointState names may arrive in any order.
    joints: [joint1, joint2, joint3]
    # Sample time h (s) of the Grunwald-Letnikov operators; finite > 0. Must equal the period
    # of the joint-state stamps (the plant's 1 ms).
    h: 0.001
    # Grunwald-Letnikov memory L (samples) of D^mu e and I^lambda U; integer >= 1 (paper: 100).
    memory: 100
    # Topic of the reference (sensor_msgs/JointState, position = theta_r, rad), paired with
    # joint_states by identical header stamp.
    reference_topic: /reference

    # ---- run time (may be changed while running; applied at the next cycle boundary) ----
    # Command saturation |u| <= effort_limit (N*m); finite > 0 (paper: 200).
    effort_limit: 200.0
    # Watchdog (s, wall time, in [0, 3600]): with no valid joint state for this long the node
    # stops commanding (publishes nothing), counts a trip and resumes on the next state.
    # 0 disables. Wall time because in lockstep simulated time stops when the loop stops.
    state_timeout: 0.5
    # Tag every command with the stamp of the state it answers
    # (layout.dim[0].label = 'joints@<sec>.<nanosec>'); false: plain ros2_control commands.
    lockstep: true
    # Publish fost_msgs/ControllerState (per-joint e, D^mu e, E, DE, U, alpha, I, u) on ~/state.
    publish_state: true
    # Node names allowed to publish on this node's inputs (the graph's plan sets its wiring);
    # [''] = no check. (ro) README "Reliability and security".
    allowed_writers: ['']
    # File with the per-run key (hex, mode 0600; scripts/run_graph writes one per run): tag the
    # outputs, accept inputs only with a valid tag of an allowed writer; '' = no tags. (ro)
    auth_key_file: ''
    # A message not attributable to an allowed writer: 'reject' it (counted) or 'stop' safely;
    # 'auto' = reject with a key, stop without. (ro)
    writer_policy: auto
    # use_sim_time (rclpy's own parameter) is set by the graph launcher; add it here to run on
    # /clock:  use_sim_time: true

    # ---- gains, one block per joint (finite; kp, kd, kupd, kupi in [0, 1e6]; mu, lambda
    # in [0, 1]). E = sat(kp e), DE = sat(kd D^mu e), U = FLC_I(E, DE),
    # alpha = FLC_II(E, DE), u = alpha (kupd U + kupi I^lambda U). ----
    joint1:
      kp: 200.0      # error gain (1/rad)
      kd: 8.0        # derivative gain (s^mu/rad)
      kupd: 25.0     # gain on the layer-I output U (N*m)
      kupi: 150.0    # gain on the fractional integral I^lambda U (N*m/s^lambda)
      mu: 0.65       # order of the derivative D^mu (dimensionless)
      lambda: 0.7    # order of the integral I^lambda (dimensionless)
    joint2:
      kp: 200.0
      kd: 8.0
      kupd: 25.0
      kupi: 150.0
      mu: 0.65
      lambda: 0.7
    joint3:
      kp: 200.0
      kd: 8.0
      kupd: 25.0
      kupi: 150.0
      mu: 0.65
      lambda: 0.7

    # QoS of the four data endpoints can be overridden at start-up (rclpy QoS overrides), e.g.
    # to face a driver that publishes best-effort joint states (the key is the resolved topic,
    # after remapping, e.g. /joint_states/measured in the graph):
    # qos_overrides:
    #   /joint_states:
    #     subscription: {reliability: best_effort, depth: 10, history: keep_last}
