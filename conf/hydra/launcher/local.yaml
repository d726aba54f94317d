# Local parallel jobs through joblib (one process per job).
defaults:
  - joblib
n_jobs: 2
backend: loky
