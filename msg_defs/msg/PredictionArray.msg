# Predictions of several vehicles made at one instant.
std_msgs/Header header
Prediction[] predictions
