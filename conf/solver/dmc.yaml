# Direct marker control. Keys and their defaults: SolverConf in mdcwarp/experiment/config.py (from
# mdcwarp.sim.SimSettings and mdcwarp.control.ControllerSettings, whose docstrings explain each):
#   dt [s] control step (adjusted to divide the capture period), settle [s], chunk [frames],
#   cutoff_hz [Hz] (null: from the data's noise by residual analysis; 0: interpolate the samples),
#   max_gap [s], vmax [m/s], amax [m/s^2], sr_eps, sr_threshold, sr_damp, lever [m/rad] (null: the
#   data's noise RMS over 0.5 rad; 0: off), posture_metric
#   (joint | mass), joint_limits, qd_limit [rad/s | m/s] (null: bounds from the data's marker
#   speeds), divergence_factor, max_reseats, init, nominal;
#   GPU throughput: kernel_code (auto | native | generic), fast_math, trial_pad [trials];
#   CPU: threads (null: every core the process may use, shared among a multirun's parallel jobs)
name: dmc
