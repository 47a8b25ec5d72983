# Parameters of arm_sim disturbance_node: input (eq. 48) and output (eq. 49) disturbances. Defaults.
# Every parameter the node declares is listed here (test_nodes.py checks it).
#
#   ros2 run arm_sim disturbance_node --ros-args \
#     --params-file $(ros2 pkg prefix arm_sim)/share/arm_sim/config/disturbance.yaml \
#     -r /commands:=/fost_controller/commands \
#     -r /commands/disturbed:=/fost_controller/commands/disturbed
#
# Topics are relative: commands -> commands/disturbed, joint_states -> joint_states/disturbed
# (the graph's plan remaps the command topics to the controller's).
#
# Types are strict: a double needs a decimal point. (ro) = read-only: start-up only.
# scripts/run_graph writes the values of a study on top of these defaults.
disturbance:
  ros__parameters:
    # Node names allowed to publish on this node's inputs (the graph's plan sets its wiring);
    # [''] = no check. (ro) README "Reliability and security".
    allowed_writers: ['']
    # File with the per-run key (hex, mode 0600; scripts/run_graph writes one per run): tag the
    # outputs, accept inputs only with a valid tag of an allowed writer; '' = no tags. (ro)
    auth_key_file: ''
    # Step h (s): k = round(t / h); signals evaluated at k * h. (ro) Range [0, 1].
    h: 0.001
    # Eq. 48 amplitude A (N*m, either sign; paper +-0.5 ... +-5), added to all joints for
    # input_t_on <= t < input_t_off. Range [-inf, inf].
    input_amplitude: 0.0
    # Disturb the command path (eq. 48). (ro)
    input_enabled: true
    # Eq. 48 switch-off time (s), >= input_t_on. Range [0, inf].
    input_t_off: 6.0
    # Eq. 48 switch-on time (s), >= 0. Range [0, inf].
    input_t_on: 2.0
    # Joint names (commands are ordered so; states are matched by name). (ro)
    joints: [joint1, joint2, joint3]
    # Output path: largest forward jump (steps) of the state stamps bridged by advancing the
    # filter; larger jumps are rejected. 0 in lockstep (every step arrives), e.g. 1000 in
    # realtime. (ro) Range [0, 2147483647].
    max_gap: 0
    # Eq. 49 pulse amplitude A (rad; paper 0.05 ... 0.5). (ro) Range [-inf, inf].
    output_amplitude: 0.0
    # Eq. 49 duty cycle (fraction of the period high). (ro) Range [0, 1].
    output_duty: 0.75
    # Disturb the measurement path (eq. 49). (ro)
    output_enabled: true
    # Eq. 49 pulse period (s), > 0. (ro) Range [0, inf].
    output_period: 4.0
    # Eq. 49 gate-on time (s), >= 0. (ro) Range [0, inf].
    output_t_on: 1.0
    # Eq. 49 filter time constant tau of 1/(tau s + 1) (s), > 0. (ro) Range [0, inf].
    output_tau_filter: 1.0
    # A message not attributable to an allowed writer: 'reject' it (counted) or 'stop' safely;
    # 'auto' = reject with a key, stop without. (ro)
    writer_policy: auto
