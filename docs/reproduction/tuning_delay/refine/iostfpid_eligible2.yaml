# Tuned gains of the iostfpid controller (scripts/tune, IPOP-CMA-ES), case tracking (10 s):
# OBF 0.0251238 (IAE 0.0250287 rad*s, IACCO 0.120152 N*m*s); with 1 step of loop delay OBF 0.0342681 (objective 0.0593919).
# Seed 1; from the gains of docs/reproduction/tuning_delay/refine/start/iostfpid_eligible2.yaml, population 12 doubled at each of 0 restarts, 500 generations, 5989 evaluations, 165 s on 2 CPUs.
# --pick eligible: seed 0's best non-chaotic point (sensitivity 2.3e-12, TV ratios <= 20) after 5653 episodes; the best found: 0.0592688.
# Bounds, history and per-link metrics: iostfpid_eligible2.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: iostfpid
    h: 0.001
    memory: 100
    alpha_integral: inside
    effort_limit: 200.0
    joint1:
      kp: 265.9774622418
      kd: 0.7327325740776616
      kupd: 61.75965484619751
      kupi: 1.5580018808519804
      mu: 1.0
      lambda: 1.0
    joint2:
      kp: 483.84403910065384
      kd: 2.0552435042625237
      kupd: 2.2951169431522374
      kupi: 25.454158534405995
      mu: 1.0
      lambda: 1.0
    joint3:
      kp: 1737.6278374786923
      kd: 1.7042022171422413
      kupd: 0.506123933000387
      kupi: 1.00176186095523
      mu: 1.0
      lambda: 1.0
