# Per-cycle state of the controller node: one entry per joint, in the node's joint order.
# Modelled on control_msgs/MultiDOFStateStamped.

std_msgs/Header header          # stamp = stamp of the joint state this cycle answered
string controller_type          # fostfpid | fofpid | iostfpid
uint64 cycle                    # control cycles computed since start or last reset
JointControllerState[] joints
