# Per-frame inverse kinematics baseline (weighted least squares over the hierarchy's markers).
name: ik
iterations: 10     # Gauss-Newton iterations per frame (warm start from the previous frame)
ik_damping: 1.0e-3 # Levenberg-Marquardt damping (relative)
cutoff_hz: null    # low-pass cut-off of the targets [Hz] (null: from the data's noise; 0: none)
