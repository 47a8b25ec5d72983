# Tuned gains of the fofpid controller (paper objective, default reading):
# OBF 0.00398103 (IAE 0.00375378 rad*s, IACCO 0.231001 N*m*s) on 10 s tracking.
# The best eligible of 10 IPOP-CMA-ES runs of scripts/tune_campaign (seed 7, 6000 episodes); record: tuning/fofpid.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: fofpid
    h: 0.001
    memory: 100
    effort_limit: 200.0
    joint1:
      kp: 892.3715684293853
      kd: 6.239283656459879
      kupd: 18.375769129645697
      kupi: 1.0956052274064527
      mu: 0.9768741486301824
      lambda: 0.421675314194714
    joint2:
      kp: 11.74817667235386
      kd: 0.06557002138212356
      kupd: 2.2391045756380357
      kupi: 1555.086939911663
      mu: 0.9899153643902795
      lambda: 0.4223770058207044
    joint3:
      kp: 475.34551147945257
      kd: 0.8336471022858135
      kupd: 1.2997062553485847
      kupi: 88.96009494048032
      mu: 0.9893163326373898
      lambda: 0.966031363654307
