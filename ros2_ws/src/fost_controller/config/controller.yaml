# Example parameters of the FOSTFPID / FOFPID / IOSTFPID controller node
# (fost_controller/controller_node.py). Every parameter the node declares is listed here.
#
#   ros2 run fost_controller controller_node --ros-args \
#     --params-file $(ros2 pkg prefix fost_controller)/share/fost_controller/config/fostfpid.yaml
#
# (the tuned gains; this file's hand-picked ones for a first try). Started on its own the node is
# a deployed controller: plain effort commands (lockstep false), the reference from
# ~/joint_trajectory or /reference (reference_mode auto; none: the first measured position is
# held), zero torque when the joint states stop or freeze for state_timeout. The graph tools
# (scripts/run_graph, run_study, the launch file) set lockstep: true and reference_mode: paired.
#
# The top-level key is the node name (the controller_name of the topics /<name>/commands,
# /<name>/state); '/**' would match any node. Nested keys are ROS parameter namespaces:
# joint1: {kp: ...} is the parameter 'joint1.kp'.
# Types are strict in a file: a double must be written with a decimal point (200.0, not 200),
# otherwise the node refuses to start ("expecting type 'DOUBLE'"). At run time an integer set
# on a double (ros2 param set /fost_controller joint1.kp 250) is taken as 250.0; every accepted
# change is logged (old -> new) and published on /parameter_events.
# The gains below are a hand-picked stable set (as fost_controller.core.simulator.DEFAULT_GAINS,
# which the node uses for any gain a file does not give); tuned gain files use the same layout.
fost_controller:
  ros__parameters:
    # ---- structural (read-only: set at start-up only) ----
    # Controller law: fostfpid (self-tuned, eq. 41), fofpid (alpha = 1, eq. 36) or
    # iostfpid (FOSTFPID with mu = lambda = 1, eq. 42; the mu/lambda below are then ignored),
    # or a baseline: pid (per joint u = kp e + ki I[e] + kd D_f[e]; gain blocks
    # <joint>: {kp (N*m/rad), ki (N*m/(rad*s)), kd (N*m*s/rad), tf (s)}, defaults 50, 5, 2,
    # 0.002) or computed_torque (tau = M(q) (rdd + kp e + kd ed + ki I[e]) + b(q, qd) on the
    # nominal model of robot_description, with the measured and reference velocities and rdd
    # the backward difference of the reference velocity; <joint>: {kp (1/s^2), ki (1/s^3),
    # kd (1/s)}, defaults 300, 1000, 30). The baselines' gains and effort_limit are read-only.
    controller_type: fostfpid
    # Joint names: order of the command vector and of ControllerState.joints; one SISO loop
    # and one block of gains (<joint>.kp ...) each. JointState names may arrive in any order.
    joints: [joint1, joint2, joint3]
    # Sample time h (s) of the Grunwald-Letnikov operators; finite > 0. Must equal the period
    # of the joint-state stamps (the plant's 1 ms).
    h: 0.001
    # Grunwald-Letnikov memory L (samples) of D^mu e and I^lambda U; integer >= 1 (paper: 100).
    memory: 100
    # Place of alpha on the integral path of eq. 41 (a reading of the paper, see
    # docs/reproduction.md): inside = kupi * I^lambda[alpha * U] (the project default, the
    # reading closest to the paper's tables), outside = alpha * kupi * I^lambda[U] (as
    # printed). Use the value the gains were tuned with (the shipped gains files name it).
    alpha_integral: inside
    # GL sums: direct (L multiply-adds per step) or blocked (equal to rounding, faster for a
    # long memory, e.g. L = 10000 for the reading gl_memory = full of a 10 s run).
    gl_scheme: direct
    # Topic of the JointState reference (position = theta_r, rad; velocity rad/s, which
    # computed_torque needs): its latest value (reference_mode auto, latest) or, paired, the
    # message with the stamp of each joint state.
    reference_topic: /reference
    # Where the reference comes from (ControllerState.reference_source on ~/state says, every
    # cycle, which one is in force):
    #   auto: the newest of a JointState on reference_topic (latest value, held until the next)
    #         and a trajectory_msgs/JointTrajectory on ~/joint_trajectory (below);
    #   latest: the JointState only;  trajectory: the JointTrajectory only;
    #   paired: the JointState whose stamp equals each joint state's (the lockstep graphs); when
    #         none fresh came for state_timeout, its last point is held (source 'held').
    # No reference yet (every mode but paired): the position measured at the first joint state
    # is held (source 'first_state'). A lost or ended reference is held, never zero torque.
    # ~/joint_trajectory as joint_trajectory_controller takes it: joint_names (every joint, any
    # order), points with time_from_start (strictly increasing), started at header.stamp (0 =
    # on reception, node clock); cubic Hermite between the points from their positions and
    # velocities (velocities absent: finite differences of the neighbours inside, 0 at the last
    # point); it starts from the reference in force unless its first point is at 0 s, replaces
    # the rest of the current one, and its last point is held afterwards (trajectory_end).
    # Accelerations are not used. Unknown or missing joints, non-increasing times, NaN,
    # mismatched lengths, or points all in the past are refused, logged and counted
    # (rejected_trajectory_* in ~/counters).
    reference_mode: auto
    # Time at which a trajectory or a held point is sampled for each joint state (auto, latest,
    # trajectory): clock = the node clock when the state arrives; stamp = the state's header
    # stamp, the driver's sampling time (the reference of that very sample whatever the
    # transport delay or a lagging /clock; header stamps of trajectories are then on the
    # driver's clock, stamp 0 starts at the newest state's stamp, and a trajectory sent before
    # any state is refused: rejected_trajectory_no_state). scripts/tune_live requires stamp.
    reference_time: clock
    # Run as its own process (controller_node), poll for the next message instead of sleeping
    # until woken: one CPU busy at 100 %, no wake-up on the path from a joint state to its
    # command. For a controller on a core of its own (taskset; run_graph pins the loop's
    # processes in realtime and sets it with --busy-poll); ignored inside a graph_container.
    busy_poll: false
    # URDF text of the arm (computed_torque only: its nominal model, ArmModel.from_urdf; the
    # joint names must be the joints above). Empty: robot_description_file is read instead.
    robot_description: ''
    # Path of the arm's URDF file (computed_torque, when robot_description is empty), e.g.
    # arm_sim's urdf/three_link_arm.urdf.
    robot_description_file: ''

    # ---- run time (may be changed while running; applied at the next cycle boundary) ----
    # Command saturation |u| <= effort_limit (N*m); finite > 0 (paper: 200).
    effort_limit: 200.0
    # Input-loss watchdog (s, wall time, in [0, 3600]); 0 disables. Armed by the first cycle.
    # When no valid, fresh joint state has arrived for this long (stopped, invalid, or only
    # repeating the last answered stamp: frozen, in every mode), the node trips, counts
    # watchdog_trips and applies timeout_policy until fresh states return; it then resumes with
    # the history kept. A repeated stamp is answered with the same command until then (the
    # lockstep plant re-publishes state 0 at start-up), so keep this above the plant's
    # republish_period (0.5 s). A paired reference silent this long is replaced by its last
    # point (counted reference_losses); the other reference modes hold theirs anyway.
    # Wall time because in lockstep simulated time stops with the loop.
    state_timeout: 1.0
    # What to publish while the inputs are lost, untagged, at timeout_rate (each one counted in
    # timeout_commands and reported on ~/state with header.frame_id naming policy and reason):
    #   zero: zero torques (safe default; an effort interface keeps applying its last command)
    #   hold: the last command sent, again
    #   none: nothing (UNSAFE with such an interface: the arm keeps the last torque)
    # SIGINT/SIGTERM always publish one final zero command before the node exits.
    timeout_policy: zero
    # Rate (Hz, wall time, in [0, 10000]) of those commands; 0 = the control rate 1/h (1 kHz).
    timeout_rate: 0.0
    # Tag every command with the stamp of the state it answers
    # (layout.dim[0].label = 'joints@<sec>.<nanosec>'), for the lockstep plant of the graphs
    # (their tools set it true); false (default): plain ros2_control effort commands, what a
    # real arm's forward_command_controller takes.
    lockstep: false
    # Publish fost_msgs/ControllerState (per-joint e, D^mu e, E, DE, U, alpha, I, u) on ~/state
    # every cycle and for every command of timeout_policy.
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
