# Tuned gains of the iostfpid controller (scripts/tune, IPOP-CMA-ES), case tracking (10 s):
# OBF 0.025246 (IAE 0.0251535 rad*s, IACCO 0.11764 N*m*s); with 1 step of loop delay OBF 0.0342605 (objective 0.0595065).
# Seed 1; from the gains of docs/reproduction/tuning_delay/refine/start/iostfpid_eligible.yaml, population 12 doubled at each of 0 restarts, 250 generations, 2989 evaluations, 78 s on 2 CPUs.
# --pick eligible: seed 1's best non-chaotic point (sensitivity 8.4e-13, TV ratios <= 20) after 2413 episodes; the best found: 0.0595065.
# Bounds, history and per-link metrics: iostfpid_eligible.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: iostfpid
    h: 0.001
    memory: 100
    alpha_integral: inside
    effort_limit: 200.0
    joint1:
      kp: 271.2776007564319
      kd: 0.7600579047023241
      kupd: 60.593690633027755
      kupi: 1.5905013610539025
      mu: 1.0
      lambda: 1.0
    joint2:
      kp: 474.3333937061856
      kd: 2.049814025006262
      kupd: 2.3168983635873746
      kupi: 25.406629608731443
      mu: 1.0
      lambda: 1.0
    joint3:
      kp: 1739.7816641973582
      kd: 1.822130106341192
      kupd: 0.49955500951153053
      kupi: 1.0163586495937353
      mu: 1.0
      lambda: 1.0
