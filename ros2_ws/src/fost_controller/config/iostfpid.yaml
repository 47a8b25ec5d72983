# Tuned gains of the iostfpid controller (scripts/tune, cuckoo search), case tracking (10 s):
# OBF 0.0196219 (IAE 0.0192339 rad*s, IACCO 0.40723 N*m*s).
# Seed 0; 25 nests, pa 0.25, beta 1.5, 100 iterations, 5025 evaluations, 329 s on 2 CPUs.
# Bounds, history and per-link metrics: tuning/iostfpid.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: iostfpid
    h: 0.001
    memory: 100
    effort_limit: 200.0
    joint1:
      kp: 406.2749372276428
      kd: 0.9234287370227859
      kupd: 21.748705207026568
      kupi: 67.07398726749253
      mu: 1.0
      lambda: 1.0
    joint2:
      kp: 175.68116849343247
      kd: 0.20756538209042819
      kupd: 17.729942290089692
      kupi: 1.0
      mu: 1.0
      lambda: 1.0
    joint3:
      kp: 172.95185037658462
      kd: 0.22451640658949065
      kupd: 17.842874043957952
      kupi: 312.82861763292664
      mu: 1.0
      lambda: 1.0
