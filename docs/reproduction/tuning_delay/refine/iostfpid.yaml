# Tuned gains of the iostfpid controller (scripts/tune, IPOP-CMA-ES), case tracking (10 s):
# OBF 0.0184368 (IAE 0.0172852 rad*s, IACCO 1.16892 N*m*s); with 1 step of loop delay OBF 0.0220921 (objective 0.0405289).
# Seed 2; from the gains of docs/reproduction/tuning_delay/refine/start/iostfpid.yaml, population 12 doubled at each of 0 restarts, 500 generations, 5989 evaluations, 155 s on 2 CPUs.
# No eligible point found (--pick eligible): these are the best found.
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
      kp: 1380.495849420351
      kd: 2.4987425437847084
      kupd: 7.443658763102446
      kupi: 75.43895405457725
      mu: 1.0
      lambda: 1.0
    joint2:
      kp: 589.9543495783894
      kd: 2.564580839124936
      kupd: 1.8901673095610205
      kupi: 25.876279905016464
      mu: 1.0
      lambda: 1.0
    joint3:
      kp: 746.8528916804814
      kd: 187.03285558441928
      kupd: 0.26729233917858525
      kupi: 3.6075447599344814
      mu: 1.0
      lambda: 1.0
