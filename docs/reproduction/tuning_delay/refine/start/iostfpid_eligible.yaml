# Tuned gains of the iostfpid controller (scripts/tune, IPOP-CMA-ES), case tracking (10 s):
# OBF 0.0537382 (IAE 0.0536758 rad*s, IACCO 0.116059 N*m*s); with 1 step of loop delay OBF 0.062668 (objective 0.116406).
# Seed 3; population 24 doubled at each of 0 restarts, 333 generations, 7992 evaluations, 1117 s on 2 CPUs.
# --pick eligible: seed 3's best non-chaotic point (sensitivity 1.6e-12, TV ratios <= 20) after 1008 episodes; the best found: 0.0400403.
# Bounds, history and per-link metrics: iostfpid.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: iostfpid
    h: 0.001
    memory: 100
    alpha_integral: inside
    effort_limit: 200.0
    joint1:
      kp: 57.92684286516011
      kd: 0.011687025352825134
      kupd: 196.09052367080275
      kupi: 3.2834320610276184
      mu: 1.0
      lambda: 1.0
    joint2:
      kp: 516.2762838602736
      kd: 1.1963111796613979
      kupd: 2.824931152110946
      kupi: 2.1993291262908725
      mu: 1.0
      lambda: 1.0
    joint3:
      kp: 309.86793506969684
      kd: 5.110696052630517
      kupd: 0.6201270974401915
      kupi: 3.3394253730923507
      mu: 1.0
      lambda: 1.0
