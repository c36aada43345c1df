# Multirun on this machine: joblib processes (`python -m stages.align -m ...`). The default.
defaults:
  - joblib
n_jobs: 2          # parallel jobs; each stage also uses n_jobs workers inside, so keep the product near the cores
