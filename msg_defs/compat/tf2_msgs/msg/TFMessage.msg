# Transforms between coordinate frames, as /tf and /tf_static carry them.
geometry_msgs/TransformStamped[] transforms
