# Parameters of arm_sim reference_node: the reference trajectories (eqs. 43-45). Defaults.
# Every parameter the node declares is listed here (test_nodes.py checks it).
#
#   ros2 run arm_sim reference_node --ros-args \
#     --params-file $(ros2 pkg prefix arm_sim)/share/arm_sim/config/reference.yaml
#
# Types are strict: a double needs a decimal point. (ro) = read-only: start-up only.
# scripts/run_graph writes the values of a study on top of these defaults.
reference:
  ros__parameters:
    # Node names allowed to publish on this node's inputs (the graph's plan sets its wiring);
    # [''] = no check. (ro) README "Reliability and security".
    allowed_writers: ['']
    # Amplitude A (rad) of eqs. 43-45, >= 0. Range [0, inf].
    amplitude: 1.0
    # File with the per-run key (hex, mode 0600; scripts/run_graph writes one per run): tag the
    # outputs, accept inputs only with a valid tag of an allowed writer; '' = no tags. (ro)
    auth_key_file: ''
    # Frequency f (Hz), >= 0; the paper has 0.2 pi rad/s = 0.1 Hz. Range [0, inf].
    frequency_hz: 0.1
    # Step h (s) of the plant: k = round(t / h), r evaluated at k * h. (ro) Range [0, 1].
    h: 0.001
    # Joint names of the published reference, one per phase. (ro)
    joints: [joint1, joint2, joint3]
    # Phases phi_i (rad) of joints 1-3 (paper: 0, -pi/4, -pi/2).
    phases: [0.0, -0.7853981633974483, -1.5707963267948966]
    # On state k also publish r_{k+1} (once), so that consumers hold it before state k+1 arrives
    # (the reference hop leaves the critical path). (ro)
    publish_ahead: true
    # A message not attributable to an allowed writer: 'reject' it (counted) or 'stop' safely;
    # 'auto' = reject with a key, stop without. (ro)
    writer_policy: auto
