# Tuned gains of the iostfpid controller (scripts/tune, cuckoo search), case tracking (10 s):
# OBF 0.0124231 (IAE 0.0122174 rad*s, IACCO 0.217927 N*m*s).
# Seed 0; 25 nests, pa 0.25, beta 1.5, 100 iterations, 5025 evaluations, 1492 s on 2 CPUs.
# Bounds, history and per-link metrics: iostfpid.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: iostfpid
    h: 0.001
    memory: 100
    effort_limit: 200.0
    joint1:
      kp: 1288.6145404003676
      kd: 4.399341170766738
      kupd: 15.159189516785702
      kupi: 2.97388543097406
      mu: 1.0
      lambda: 1.0
    joint2:
      kp: 492.607523332383
      kd: 0.18372578854719812
      kupd: 18.424798057727415
      kupi: 1.1437883724094648
      mu: 1.0
      lambda: 1.0
    joint3:
      kp: 1245.4104342995481
      kd: 2.257878480829322
      kupd: 0.8016161390647618
      kupi: 1.011517151295137
      mu: 1.0
      lambda: 1.0
