# A drive command for a car with front-wheel Ackermann steering: the virtual (bicycle-model) steering
# angle and the longitudinal speed and acceleration a tracking controller asks for.
float32 steering_angle           # [rad], positive = left
float32 steering_angle_velocity  # [rad/s]; 0 = as fast as the actuator can
float32 speed                    # [m/s]
float32 acceleration             # [m/s^2]
float32 jerk                     # [m/s^3]; 0 = as fast as the actuator can
