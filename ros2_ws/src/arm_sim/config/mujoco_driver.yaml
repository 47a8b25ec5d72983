# Parameters of arm_sim mujoco_driver_node: a stand-in arm driver on MuJoCo (the URDF arm),
# /joint_states out at `rate`, effort commands in on /<controller_name>/commands. Defaults.
# Every parameter the node declares is listed here (test_mujoco_driver.py checks it);
# `mujoco_driver_node --help` prints the same.
#
#   ros2 run arm_sim mujoco_driver_node --ros-args \
#     --params-file $(ros2 pkg prefix arm_sim)/share/arm_sim/config/mujoco_driver.yaml
#
# Types are strict: a double needs a decimal point. (ro) = read-only: start-up only.
mujoco_driver:
  ros__parameters:
    # publish_clock: publish /clock every this many seconds of the arm's clock (rounded to whole
    # cycles; 0 = every cycle), [0, 1]. A use_sim_time controller samples its trajectory at its
    # clock: a coarser clock makes its reference a staircase. (ro)
    clock_period: 0.0
    # A command received by cycle n acts from cycle n + d (cycles), [0, 10000]. (ro)
    command_delay: 0
    # A command older than this (s, wall) is lost: timeout_action; 0 = never, [0, 3600].
    command_timeout: 0.1
    # Commands are taken on /<controller_name>/commands (std_msgs/Float64MultiArray, as
    # forward_command_controller). (ro)
    controller_name: fost_controller
    # Torque saturation: tau = clip(c, -limit, limit) (N*m), > 0. (ro)
    effort_limit: 200.0
    # Position quantum of the encoders (rad), [0, 1]; 0 = exact. (ro)
    encoder_resolution: 0.0
    # Time constant of the soft friction constraint (s), [2 timestep, 1]: a joint loaded below its
    # friction creeps at a speed proportional to it. (ro)
    friction_timeconst: 0.002
    # Gravitational acceleration along -y of base_link (m/s^2), >= 0. (ro)
    g: 9.8
    # theta at start (rad); the arm starts at rest and braked. (ro)
    initial_position: [0.0, 0.0, 0.0]
    # MuJoCo integrator, one of ('rk4', 'euler', 'implicitfast', 'implicit') (rk4 = the plant's
    # scheme). (ro)
    integrator: rk4
    # Viscous damping per joint (N*m*s/rad), >= 0. (ro)
    joint_damping: [0.0, 0.0, 0.0]
    # Coulomb friction torque per joint (N*m), >= 0 (MuJoCo frictionloss, a soft constraint). (ro)
    joint_friction: [0.0, 0.0, 0.0]
    # Joint names of the URDF, in the order of /joint_states and of the command vector. (ro)
    joints: [joint1, joint2, joint3]
    # A cycle later than this (s) re-anchors the physics clock instead of integrating the gap
    # (counted resyncs), (0, 10]. (ro)
    max_catch_up: 0.05
    # Divergence threshold on |thetadot_i| (rad/s), > 0: beyond it the node exits with code 1. (ro)
    max_velocity: 1000.0
    # Rotational inertia given to each link (kg*m^2), (1e-15, 1e-6]: MuJoCo refuses the point
    # masses' zero. (ro)
    min_inertia: 1.0e-12
    # With synchronous: true, at most rate cycles per second of wall time; false, each cycle as
    # soon as the previous one is answered (a simulated arm faster than real time: the same loop,
    # stamps on its own clock). Ignored without synchronous. (ro)
    paced: true
    # Each cycle starts up to this long after its slot (s, uniform, seeded), [0, 1/rate). (ro)
    period_jitter: 0.0
    # Also publish /clock (rosgraph_msgs/Clock) with the stamp of each state, for nodes with
    # use_sim_time (with synchronous: the controller then times its trajectories on the arm's
    # clock), every clock_period. (ro)
    publish_clock: false
    # Cycles per second (Hz), [1, 10000]: one /joint_states per cycle. (ro)
    rate: 1000.0
    # Seed of the jitter draws, >= 0. (ro)
    seed: 0
    # False: the physics follows the wall clock (a real arm: a late command is applied late). True:
    # a simulated arm that waits for its controller (as ros2_control simulation back ends step the
    # controller inside the simulation): each cycle integrates one period (1/rate, a whole number
    # of timesteps) with the first command received after the state it published, waiting up to
    # command_timeout; delay-free under any load, at most rate cycles per second; stamps on the
    # driver's clock (start + k / rate). (ro)
    synchronous: false
    # On loss of commands, one of ('brake', 'zero', 'hold'): brake (hold the joints where they are,
    # at rest), zero (zero torque: the arm falls), hold (the last torque). Before the first
    # command: brake.
    timeout_action: brake
    # Physics step (s), (0, 0.01]; the physics follows the wall clock. (ro)
    timestep: 0.001
    # The arm's URDF; '' = arm_sim's share/arm_sim/urdf/three_link_arm.urdf. (ro)
    urdf_file: ''
