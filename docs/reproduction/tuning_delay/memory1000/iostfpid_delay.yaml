# Tuned gains of the iostfpid controller (scripts/tune, IPOP-CMA-ES), case tracking (10 s):
# OBF 0.0129407 (IAE 0.012818 rad*s, IACCO 0.135585 N*m*s); with 1 step of loop delay OBF 0.0151926 (objective 0.0281334).
# Seed 0; population 24 doubled at each of 0 restarts, 250 generations, 6000 evaluations, 1170 s on 2 CPUs.
# --pick eligible: seed 0's best non-chaotic point (sensitivity 1.8e-12, TV ratios <= 20) after 5928 episodes; the best found: 0.0281334.
# Bounds, history and per-link metrics: iostfpid_delay.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: iostfpid
    h: 0.001
    memory: 1000
    alpha_integral: inside
    effort_limit: 200.0
    joint1:
      kp: 53.206913342551225
      kd: 0.622903761313055
      kupd: 199.999779076735
      kupi: 1349.3135197157985
      mu: 1.0
      lambda: 1.0
    joint2:
      kp: 352.9628677921555
      kd: 2.328605492472265
      kupd: 3.173582863046401
      kupi: 18.105032356920535
      mu: 1.0
      lambda: 1.0
    joint3:
      kp: 199.4276790829994
      kd: 0.15678731147427333
      kupd: 2.6906441055383166
      kupi: 38.36941327913006
      mu: 1.0
      lambda: 1.0
