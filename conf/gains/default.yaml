# Servo gains per level (a scalar applies to every level): xdd* = xdd_d + kv (xd_d - xd) + kp (x_d - x)
kp: 400.0          # [1/s^2]
kv: 40.0           # [1/s]  (critically damped with kp = 400)
posture_kp: 400.0  # [1/s^2] null-space posture stiffness (joint-metric projection)
posture_kv: 40.0   # [1/s]   null-space posture damping (critical with posture_kp = 400)
