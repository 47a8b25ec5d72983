# Tuned gains of the iostfpid controller (paper objective, default reading):
# OBF 0.00401073 (IAE 0.00368412 rad*s, IACCO 0.330301 N*m*s) on 10 s tracking.
# The best eligible of 10 IPOP-CMA-ES runs of scripts/tune_campaign (seed 6, 6000 episodes); record: tuning/iostfpid.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: iostfpid
    h: 0.001
    memory: 100
    alpha_integral: inside
    effort_limit: 200.0
    joint1:
      kp: 2262.301312827832
      kd: 6.012235720996236
      kupd: 22.77012389781022
      kupi: 337.57581253236145
      mu: 1.0
      lambda: 1.0
    joint2:
      kp: 87.85983461482141
      kd: 0.2838429484470085
      kupd: 196.5910193072244
      kupi: 1997.5047897761874
      mu: 1.0
      lambda: 1.0
    joint3:
      kp: 3262.483788747215
      kd: 1.7827863874471268
      kupd: 0.8219740739220872
      kupi: 22.021369825405632
      mu: 1.0
      lambda: 1.0
