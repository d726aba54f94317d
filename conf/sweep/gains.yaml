# Gain grid (64 points, one batch): servo kp x kv, same gains on every level.
kp: [25.0, 50.0, 100.0, 200.0, 400.0, 800.0, 1600.0, 3200.0]   # [1/s^2]
kv: [5.0, 10.0, 20.0, 40.0, 60.0, 80.0, 120.0, 160.0]           # [1/s]
