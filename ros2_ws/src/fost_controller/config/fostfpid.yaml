# Tuned gains of the fostfpid controller (scripts/tune, cuckoo search), case tracking (10 s):
# OBF 0.0157862 (IAE 0.0137583 rad*s, IACCO 2.04164 N*m*s).
# Seed 0; 25 nests, pa 0.25, beta 1.5, 100 iterations, 5025 evaluations, 476 s on 2 CPUs.
# Bounds, history and per-link metrics: tuning/fostfpid.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: fostfpid
    h: 0.001
    memory: 100
    effort_limit: 200.0
    joint1:
      kp: 144.6475833547146
      kd: 0.5458449099630986
      kupd: 194.60093277773856
      kupi: 808.6838354279107
      mu: 0.99
      lambda: 0.8161377835407926
    joint2:
      kp: 456.22723527179556
      kd: 8.629547768330918
      kupd: 6.797598094026466
      kupi: 2.7589906549586627
      mu: 0.7592765324198121
      lambda: 0.20418377138305643
    joint3:
      kp: 143.83923755934643
      kd: 6.236114872667927
      kupd: 0.8184322117576632
      kupi: 89.30742427394658
      mu: 0.9836444197525316
      lambda: 0.7969288476736397
