# Tuned gains of the fostfpid controller (scripts/tune, IPOP-CMA-ES), case tracking (10 s):
# OBF 0.0112003 (IAE 0.0110743 rad*s, IACCO 0.137157 N*m*s); with 1 step of loop delay OBF 0.0154237 (objective 0.026624).
# Seed 0; population 24 doubled at each of 0 restarts, 250 generations, 6000 evaluations, 1277 s on 2 CPUs.
# --pick eligible: seed 0's best non-chaotic point (sensitivity 3.4e-12, TV ratios <= 20) after 3648 episodes; the best found: 0.0249015.
# Bounds, history and per-link metrics: fostfpid_delay.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: fostfpid
    h: 0.001
    memory: 1000
    alpha_integral: inside
    effort_limit: 200.0
    joint1:
      kp: 780.8621342708195
      kd: 4.547405336014236
      kupd: 10.688996334937228
      kupi: 39.83005459393899
      mu: 0.9612419626443403
      lambda: 0.8791563391115472
    joint2:
      kp: 326.3474995857841
      kd: 2.858964382606764
      kupd: 2.941387175486588
      kupi: 18.59192046529034
      mu: 0.9859677661760128
      lambda: 0.9826249337311832
    joint3:
      kp: 4256.82970030591
      kd: 4.873302551911719
      kupd: 0.13805781386124463
      kupi: 1.0046225110615243
      mu: 0.9895459162099463
      lambda: 0.5256644098790226
