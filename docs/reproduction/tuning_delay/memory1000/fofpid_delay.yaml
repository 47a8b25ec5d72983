# Tuned gains of the fofpid controller (scripts/tune, IPOP-CMA-ES), case tracking (10 s):
# OBF 0.00506517 (IAE 0.00494511 rad*s, IACCO 0.125008 N*m*s); with 1 step of loop delay OBF 0.00568722 (objective 0.0107524).
# Seed 0; population 24 doubled at each of 0 restarts, 250 generations, 6000 evaluations, 1236 s on 2 CPUs.
# --pick eligible: seed 0's best non-chaotic point (sensitivity 2.7e-12, TV ratios <= 20) after 5784 episodes; the best found: 0.0107524.
# Bounds, history and per-link metrics: fofpid_delay.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: fofpid
    h: 0.001
    memory: 1000
    effort_limit: 200.0
    joint1:
      kp: 185.25336884186464
      kd: 3.828983132543202
      kupd: 11.916532988784308
      kupi: 86.76955858389105
      mu: 0.9890778547507525
      lambda: 0.8850253521018008
    joint2:
      kp: 189.34811744568896
      kd: 0.25781501102567606
      kupd: 1.5129787891365716
      kupi: 108.95453777598237
      mu: 0.9317768896069942
      lambda: 0.6280901955245524
    joint3:
      kp: 33.70270313008759
      kd: 0.2412251423648883
      kupd: 3.1841470899257835
      kupi: 70.73322385971979
      mu: 0.9882991505912125
      lambda: 0.9435919798306895
