# Tuned gains of the fostfpid controller (scripts/tune, cuckoo search), case tracking (10 s):
# OBF 0.0342483 (IAE 0.0341619 rad*s, IACCO 0.120588 N*m*s); deployable objective 0.0395177 (chatter penalty 5.269, weight 0.001).
# Seed 0; 25 nests, pa 0.25, beta 1.5, 100 iterations, 5025 evaluations, 1009 s on 2 CPUs.
# Bounds, history and per-link metrics: fostfpid.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: fostfpid
    h: 0.001
    memory: 100
    effort_limit: 200.0
    joint1:
      kp: 632.8320823722663
      kd: 29.116442430438827
      kupd: 11.737622708920263
      kupi: 52.85895318855271
      mu: 0.7997190206937541
      lambda: 0.46130104527195465
    joint2:
      kp: 60.04590156209674
      kd: 25.788984960993183
      kupd: 16.585158961903577
      kupi: 1.319643681744041
      mu: 0.4587006681528434
      lambda: 0.3659786421878727
    joint3:
      kp: 132.474951654791
      kd: 49.37553106461998
      kupd: 1.374589238526585
      kupi: 9.049778241711955
      mu: 0.2689338604189713
      lambda: 0.8498074282494773
