# Tuned gains of the fostfpid controller (paper objective, default reading), case tracking (10 s):
# OBF 0.00460754 (IAE 0.00443369 rad*s, IACCO 0.178283 N*m*s).
# A local CMA-ES from docs/reproduction/tuning/refine/start/fostfpid.yaml (step 0.01 of the box, population 12, no restart, 6000 candidates a seed, seeds 0, 1, 2);
# --pick eligible: seed 0's best non-chaotic point (sensitivity 4.7e-10, TV ratios <= 20) after 4645 candidates; best found 0.00458545.
# Record: tuning/fostfpid.json (command, every seed, the checks)
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: fostfpid
    h: 0.001
    memory: 100
    alpha_integral: inside
    effort_limit: 200.0
    joint1:
      kp: 1690.3944424896665
      kd: 14.158386692059727
      kupd: 18.72380634375356
      kupi: 134.18780534748953
      mu: 0.973944938865858
      lambda: 0.9844167736548511
    joint2:
      kp: 1068.12798101463
      kd: 2.4176835374450136
      kupd: 0.3522295141239513
      kupi: 27.980195883705182
      mu: 0.9845146383854938
      lambda: 0.22108102321149495
    joint3:
      kp: 2140.805028967519
      kd: 5.007430678083138
      kupd: 0.5624403607931643
      kupi: 27.349812405833667
      mu: 0.9880305641136025
      lambda: 0.8392702541240393
