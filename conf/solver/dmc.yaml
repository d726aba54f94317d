# Direct marker control settings.
name: dmc
dt: 0.001          # [s] target control step (adjusted to divide the capture period)
settle: 1.0        # [s] settle phase on the first frame before t = 0
chunk: 256         # frames recorded per kernel launch
cutoff_hz: null    # low-pass cut-off of the goals [Hz]; null = interpolate the samples
max_gap: 0.1       # [s] gaps up to this long are spline-filled
vmax: 1.0          # [m/s] saturation of the position-error velocity
sr_eps: 1.0e-5     # relative cut-off on a row's residual Lambda^-1 (singularity robustness)
sr_damp: 1.0e-2     # relative damping lambda of the task-space inverse (near-singular directions)
posture_metric: joint  # null-space metric of the posture: joint (Euclidean) | mass (dynamically consistent)
joint_limits: false
qd_limit: 100.0    # [rad/s | m/s] divergence threshold
kernel_code: auto  # step kernels: native (tree solves compiled for the skeleton; auto) | generic (run-time tree walks)
fast_math: true    # GPU step kernels with CUDA fast math (flush-to-zero, ~2 ulp division/sqrt); the CPU step never
