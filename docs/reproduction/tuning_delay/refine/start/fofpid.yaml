# Tuned gains of the fofpid controller (delay objective, default reading):
# OBF 0.0134397 (IAE 0.01321 rad*s, IACCO 0.24286 N*m*s) on 10 s tracking.
# The best eligible of 3 IPOP-CMA-ES runs of scripts/tune_campaign (seed 2, 6000 episodes); record: tuning/fofpid_delay.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: fofpid
    h: 0.001
    memory: 100
    effort_limit: 200.0
    joint1:
      kp: 734.6164641906054
      kd: 4.823082215252283
      kupd: 2.1618105420777143
      kupi: 17.417746374080714
      mu: 0.9819952684647788
      lambda: 0.3444365076869906
    joint2:
      kp: 406.57197895443556
      kd: 9.979281225218386
      kupd: 0.9658601050146679
      kupi: 10.04348392378322
      mu: 0.9895255721549804
      lambda: 0.6745595374687158
    joint3:
      kp: 3552.312800004811
      kd: 3.8238758037643774
      kupd: 0.22208052589309848
      kupi: 1.444938845388073
      mu: 0.9892740310132281
      lambda: 0.9272987219560761
