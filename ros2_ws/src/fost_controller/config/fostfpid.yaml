# Tuned gains of the fostfpid controller (scripts/tune, cuckoo search), case tracking (10 s):
# OBF 0.0164145 (IAE 0.0161833 rad*s, IACCO 0.247399 N*m*s); deployable objective 0.0276121 (chatter penalty 11.2, weight 0.001).
# Seed 4; 25 nests, pa 0.25, beta 1.5, 100 iterations, 5025 evaluations, 43 s on 2 CPUs.
# Bounds, history and per-link metrics: tuning/fostfpid.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: fostfpid
    h: 0.001
    memory: 100
    alpha_integral: inside
    effort_limit: 200.0
    joint1:
      kp: 313.5433981657075
      kd: 16.067548958664013
      kupd: 36.47381342351729
      kupi: 6.180120167835225
      mu: 0.7442994274079717
      lambda: 0.5123641832882349
    joint2:
      kp: 719.9207302326267
      kd: 3.087753761655472
      kupd: 6.149608618101556
      kupi: 30.264474659728368
      mu: 0.9558454152293789
      lambda: 0.5047087298033432
    joint3:
      kp: 294.36041477499293
      kd: 2.460463481899055
      kupd: 0.7911872952025364
      kupi: 10.673650128518075
      mu: 0.8429926901128932
      lambda: 0.5181061923631868
