# Parameters of arm_sim noise_node: sensor noise (eq. 50). Defaults.
# Every parameter the node declares is listed here (test_nodes.py checks it).
#
#   ros2 run arm_sim noise_node --ros-args \
#     --params-file $(ros2 pkg prefix arm_sim)/share/arm_sim/config/noise.yaml
#
# Types are strict: a double needs a decimal point. (ro) = read-only: start-up only.
# scripts/run_graph writes the values of a study on top of these defaults.
noise:
  ros__parameters:
    # Node names allowed to publish on this node's inputs (the graph's plan sets its wiring);
    # [''] = no check. (ro) README "Reliability and security".
    allowed_writers: ['']
    # File with the per-run key (hex, mode 0600; scripts/run_graph writes one per run): tag the
    # outputs, accept inputs only with a valid tag of an allowed writer; '' = no tags. (ro)
    auth_key_file: ''
    # Step h (s) of the stamps: k = round(t / h). (ro) Range [0, 1].
    h: 0.001
    # Sample-and-hold time of rand (s), a multiple of h: a new draw every hold / h steps (the
    # reading key noise_hold; 0.001 = every step). (ro) Range [0, 1e+06].
    hold: 0.001
    # Joint names (inputs are matched by name). (ro)
    joints: [joint1, joint2, joint3]
    # Law of rand (the reading key noise_law): uniform_pm1 (U(-1, 1)) or uniform_01 (U(0, 1),
    # MATLAB rand). (ro)
    law: uniform_pm1
    # Largest forward jump (steps) of the stamps bridged by drawing the missing steps; larger
    # jumps are rejected. 0 in lockstep. (ro) Range [0, 2147483647].
    max_gap: 0
    # Noise level per (fraction of the reference, >= 0; paper 0.001 ... 0.010): y = y' + r * per *
    # U(-1, 1). Range [0, 1e+06].
    per: 0.0
    # Seed of numpy.random.default_rng (integer >= 0): runs are repeatable. (ro) Range [0,
    # 9223372036854775807].
    seed: 0
    # A message not attributable to an allowed writer: 'reject' it (counted) or 'stop' safely;
    # 'auto' = reject with a key, stop without. (ro)
    writer_policy: auto
