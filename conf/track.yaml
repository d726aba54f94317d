# Main job: reconstruct marker data by direct marker control and write results + figures.
# python experiments/track.py [group=option] [key=value ...]
defaults:
  - model: default
  - markers: paper
  - gains: default
  - data: tai_chi
  - solver: dmc
  - _self_

device: auto        # cpu | cuda | cuda:N | auto (GPU when present)
dtype: float32      # float32 | float64
plots: true         # write the paper's figures (PNG + PDF)
plot_trial: 0
results: results.h5 # file name inside Hydra's output directory

hydra:
  job:
    chdir: false
