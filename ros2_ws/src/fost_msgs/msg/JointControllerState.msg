# State of one joint's FOSTFPID/FOFPID/IOSTFPID loop for one control cycle.
# Modelled on control_msgs/SingleDOFState, extended with the fuzzy-layer internals.

string name                 # joint name, as in sensor_msgs/JointState.name
float64 reference           # theta_r, rad
float64 measured            # theta as seen by the controller (after disturbance/noise), rad
float64 error               # e = theta_r - measured, rad
float64 error_derivative    # D^mu e (Grunwald-Letnikov, order mu), rad/s^mu
float64 fuzzy_e             # E = sat(kp * e), dimensionless, in [-1, 1]
float64 fuzzy_de            # DE = sat(kd * D^mu e), dimensionless, in [-1, 1]
float64 layer1_output       # U = FLC_I(E, DE), dimensionless, in [-1, 1]
float64 alpha               # self-tuning gain FLC_II(E, DE), in [0, 1] (1 for FOFPID)
float64 integral            # I^lambda U (Grunwald-Letnikov, order -lambda), s^lambda
float64 effort_unsaturated  # u = alpha (kupd U + kupi I^lambda U), N*m
float64 effort              # command sent, u clipped to +-effort_limit, N*m
