# Tuned gains of the fostfpid controller (delay objective, default reading):
# OBF 0.0225757 (IAE 0.0222647 rad*s, IACCO 0.333284 N*m*s) on 10 s tracking.
# The best eligible of 2 IPOP-CMA-ES runs of scripts/tune_campaign (seed 1, 6000 episodes); record: tuning/fostfpid_delay.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: fostfpid
    h: 0.001
    memory: 100
    alpha_integral: inside
    effort_limit: 200.0
    joint1:
      kp: 930.6891101039231
      kd: 5.036401089811594
      kupd: 8.009244149439192
      kupi: 64.68783079192522
      mu: 0.9832434109685434
      lambda: 0.8167782876912222
    joint2:
      kp: 952.9601742234885
      kd: 2.1649478803728863
      kupd: 1.7589926480073703
      kupi: 7.519503489660232
      mu: 0.9095358512726486
      lambda: 0.7134571096892068
    joint3:
      kp: 457.5922604118893
      kd: 4.089840840810839
      kupd: 0.42598516794117136
      kupi: 8.816813784340772
      mu: 0.9857985627725808
      lambda: 0.964547864649685
