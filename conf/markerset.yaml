# experiments/markerset.py: fit model.markerset (labels and segments, offsets optional) to the
# static trial data.path (or data.static) and write the fitted set (out, default: in the output folder).
defaults:
  - markerset_schema
  - model: default
  - data: trc
  - _self_

out: null    # path of the fitted YAML
name: null   # name of the fitted set (default: <set>_fitted)
