# Tuned gains of the iostfpid controller (scripts/tune, cuckoo search), case tracking (10 s):
# OBF 0.0130373 (IAE 0.0125367 rad*s, IACCO 0.513131 N*m*s).
# Seed 3; 25 nests, pa 0.25, beta 1.5, 100 iterations, 5025 evaluations, 45 s on 2 CPUs.
# Bounds, history and per-link metrics: tuning/iostfpid.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: iostfpid
    h: 0.001
    memory: 100
    alpha_integral: inside
    effort_limit: 200.0
    joint1:
      kp: 262.15773976900044
      kd: 0.46399977694433786
      kupd: 112.96179416300046
      kupi: 13.114829097152876
      mu: 1.0
      lambda: 1.0
    joint2:
      kp: 1935.9743890526283
      kd: 5.776134327327458
      kupd: 2.5538674993035166
      kupi: 25.196739511178176
      mu: 1.0
      lambda: 1.0
    joint3:
      kp: 955.3364851620566
      kd: 1.3972202563883966
      kupd: 1.2985161101917957
      kupi: 34.01410467349473
      mu: 1.0
      lambda: 1.0
