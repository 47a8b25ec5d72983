# Tuned gains of the fofpid controller (delay objective, default reading), case tracking (10 s):
# OBF 0.0128535 (IAE 0.0127881 rad*s, IACCO 0.0781453 N*m*s); with 1 step of loop delay OBF 0.0195842.
# A local CMA-ES from docs/reproduction/tuning_delay/refine/start/fofpid.yaml (step 0.01 of the box, population 12, no restart, 6000 candidates a seed, seeds 0, 1, 2);
# --pick eligible: seed 1's best non-chaotic point (sensitivity 1e-11, TV ratios <= 20) after 5869 candidates; best found 0.0324377.
# Record: tuning/fofpid_delay.json (command, every seed, the checks)
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: fofpid
    h: 0.001
    memory: 100
    effort_limit: 200.0
    joint1:
      kp: 693.5793079149643
      kd: 5.873263140821364
      kupd: 1.803165516321756
      kupi: 23.11483006022135
      mu: 0.9568947426735919
      lambda: 0.3819258377974107
    joint2:
      kp: 218.20686148281902
      kd: 2.956005233420213
      kupd: 0.9269363986453976
      kupi: 17.684558606837083
      mu: 0.9878140210020281
      lambda: 0.6837499413666074
    joint3:
      kp: 2123.0936533846993
      kd: 20.301681132253268
      kupd: 0.11474097910597196
      kupi: 2.0711721795950395
      mu: 0.9879364005377966
      lambda: 0.8931639442971002
