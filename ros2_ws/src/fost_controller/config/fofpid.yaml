# Tuned gains of the fofpid controller (paper objective, default reading), case tracking (10 s):
# OBF 0.00375944 (IAE 0.00357241 rad*s, IACCO 0.190599 N*m*s).
# A local CMA-ES from docs/reproduction/tuning/refine/start/fofpid.yaml (step 0.01 of the box, population 12, no restart, 6000 candidates a seed, seeds 0, 1, 2);
# --pick eligible: seed 0's best non-chaotic point (sensitivity 4.6e-10, TV ratios <= 20) after 5977 candidates; best found 0.00375944.
# Record: tuning/fofpid.json (command, every seed, the checks)
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: fofpid
    h: 0.001
    memory: 100
    effort_limit: 200.0
    joint1:
      kp: 1003.724970774831
      kd: 6.490810511526207
      kupd: 18.538161625268092
      kupi: 1.0095610545866716
      mu: 0.9879226772745916
      lambda: 0.4218043706225385
    joint2:
      kp: 10.715056367223987
      kd: 0.059411411635085724
      kupd: 2.726575038777256
      kupi: 1806.6243701786073
      mu: 0.9897064349100196
      lambda: 0.4424785916009868
    joint3:
      kp: 503.01705423059286
      kd: 0.827524700553823
      kupd: 1.269118085353228
      kupi: 85.88343071362559
      mu: 0.9869466977929177
      lambda: 0.9832630871006452
