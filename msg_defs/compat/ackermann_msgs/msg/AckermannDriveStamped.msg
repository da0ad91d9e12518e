# A stamped drive command: header.stamp is the time of the state it answers.
std_msgs/Header header
AckermannDrive drive
