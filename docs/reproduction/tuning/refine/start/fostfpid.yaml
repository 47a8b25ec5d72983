# Tuned gains of the fostfpid controller (deployable objective, default reading):
# OBF 0.00688929 (IAE 0.00683858 rad*s, IACCO 0.0575505 N*m*s) on 10 s tracking.
# The best eligible of 10 IPOP-CMA-ES runs of scripts/tune_campaign (seed 6, 6000 episodes); record: tuning/fostfpid.json
# Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>
fost_controller:
  ros__parameters:
    controller_type: fostfpid
    h: 0.001
    memory: 100
    alpha_integral: inside
    effort_limit: 200.0
    joint1:
      kp: 1517.522287581105
      kd: 8.877576504217139
      kupd: 12.555658190261132
      kupi: 95.55311045647775
      mu: 0.9221880802496704
      lambda: 0.9673055499495591
    joint2:
      kp: 612.6113871002586
      kd: 1.6062934906245927
      kupd: 0.3098820563023033
      kupi: 23.341033662421367
      mu: 0.9899762310981471
      lambda: 0.12516516503168507
    joint3:
      kp: 2595.5789740243595
      kd: 17.15907850954903
      kupd: 0.22578553282245178
      kupi: 10.347396589199805
      mu: 0.9681539603962103
      lambda: 0.7087327385993664
