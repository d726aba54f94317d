# Main job: reconstruct marker data by direct marker control and write results + figures.
#   python experiments/track.py [group=option] [key=value ...]
# Sweeps inside one job (one batch, trial axis): +sweep=gains | +sweep=ordering | +sweep=scaling
# Sweeps across jobs: --multirun key=a,b [hydra/launcher=local|slurm|local_submitit]
defaults:
  - track_schema
  - model: default
  - markers: paper
  - gains: default
  - data: tai_chi
  - solver: dmc
  - _self_

device: auto        # cpu | cuda | cuda:N | auto (GPU when present)
dtype: float32      # float32 | float64
plots: true         # the paper's figures (PNG + PDF) for one trial, plus sweep comparisons
plot_trial: 0       # trial of the figures for a single-trial job (sweeps plot their best trial)
animate: false      # stick-figure GIF of plot_trial
animate_fps: 15.0
results: results.h5 # file name inside Hydra's output directory
stream: auto        # stream frames to the file chunk by chunk: auto (when they would exceed 2 GiB) | true | false

hydra:
  job:
    chdir: false
  callbacks:
    warm_kernels:
      _target_: mdcwarp.experiment.callbacks.WarmKernels
