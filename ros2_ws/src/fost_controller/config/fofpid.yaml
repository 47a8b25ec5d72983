# Tuned gains of the fofpid controller (scripts/tune, cuckoo search), case tracking (10 s):
# OBF 0.0177575 (IAE 0.0176464 rad*s, IACCO 0.128706 N*m*s).
# Seed 0; 25 nests, pa 0.25, beta 1.5, 100 iterations, 5025 evaluations, 406 s on 2 CPUs.
# Bounds, history and per-link metrics: tuning/fofpid.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: fofpid
    h: 0.001
    memory: 100
    effort_limit: 200.0
    joint1:
      kp: 421.4988150374168
      kd: 2.735682958063351
      kupd: 14.94304932349446
      kupi: 6.219886613847352
      mu: 0.8727535044132139
      lambda: 0.3703503507451449
    joint2:
      kp: 17.55773315589652
      kd: 0.6472956559794653
      kupd: 39.81431778262409
      kupi: 1.3239609457624115
      mu: 0.844828960651811
      lambda: 0.12679539303820236
    joint3:
      kp: 214.04156410420237
      kd: 0.08743262330059887
      kupd: 2.5214816888668232
      kupi: 2.425231774226614
      mu: 0.9786112284885674
      lambda: 0.2513997692216674
