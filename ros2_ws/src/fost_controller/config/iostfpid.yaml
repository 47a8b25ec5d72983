# Tuned gains of the iostfpid controller (paper objective, default reading), case tracking (10 s):
# OBF 0.00394143 (IAE 0.00362541 rad*s, IACCO 0.319642 N*m*s).
# A local CMA-ES from docs/reproduction/tuning/refine/start/iostfpid.yaml (step 0.01 of the box, population 12, no restart, 6000 candidates a seed, seeds 0, 1, 2);
# --pick eligible: seed 2's best non-chaotic point (sensitivity 4.1e-10, TV ratios <= 20) after 5761 candidates; best found 0.00394127.
# Record: tuning/iostfpid.json (command, every seed, the checks)
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: iostfpid
    h: 0.001
    memory: 100
    alpha_integral: inside
    effort_limit: 200.0
    joint1:
      kp: 2321.6102034612586
      kd: 5.650126715722547
      kupd: 22.83601977372634
      kupi: 330.40769555448685
      mu: 1.0
      lambda: 1.0
    joint2:
      kp: 98.86421983714743
      kd: 0.3528449414595566
      kupd: 153.72957637296756
      kupi: 1997.1646388914485
      mu: 1.0
      lambda: 1.0
    joint3:
      kp: 3313.8301800780555
      kd: 1.9001884182570474
      kupd: 0.8417206855442895
      kupi: 22.49583185985637
      mu: 1.0
      lambda: 1.0
