# Servo gains per level (a scalar applies to every level): xdd* = xdd_d + kv (xd_d - xd) + kp (x_d - x).
# Keys and their defaults: GainsConf in mdcwarp/experiment/config.py (from mdcwarp.control.TaskSpec).
#   kp [1/s^2], kv [1/s] (one value or one per level), posture_kp [1/s^2] and posture_kv [1/s]
#   (null-space posture stiffness and damping)
