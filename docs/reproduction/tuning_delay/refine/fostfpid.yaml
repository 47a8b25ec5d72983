# Tuned gains of the fostfpid controller (scripts/tune, IPOP-CMA-ES), case tracking (10 s):
# OBF 0.0154007 (IAE 0.0152098 rad*s, IACCO 0.206094 N*m*s); with 1 step of loop delay OBF 0.0218005 (objective 0.0372012).
# Seed 2; from the gains of docs/reproduction/tuning_delay/refine/start/fostfpid.yaml, population 12 doubled at each of 0 restarts, 500 generations, 5989 evaluations, 278 s on 2 CPUs.
# --pick eligible: seed 2's best non-chaotic point (sensitivity 4.3e-12, TV ratios <= 20) after 5773 episodes; the best found: 0.0372012.
# Bounds, history and per-link metrics: fostfpid.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: fostfpid
    h: 0.001
    memory: 100
    alpha_integral: inside
    effort_limit: 200.0
    joint1:
      kp: 1578.6735175558915
      kd: 2.952664677792108
      kupd: 5.388941655000319
      kupi: 60.11641320403193
      mu: 0.9783422013730754
      lambda: 0.819101405893765
    joint2:
      kp: 615.9544428820133
      kd: 5.349533921051469
      kupd: 1.3621642487908006
      kupi: 14.64169945865268
      mu: 0.9877872020022482
      lambda: 0.7512020885561759
    joint3:
      kp: 3781.026986687218
      kd: 3.7122877144269704
      kupd: 0.2488056442725921
      kupi: 3.150280094622038
      mu: 0.9861632822798185
      lambda: 0.9889287282904536
