# States of several vehicles at one instant (e.g. all opponents).
std_msgs/Header header
VehicleState[] states
