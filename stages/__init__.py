"""Thin pipeline stages: each loads its inputs, calls the ``landmarks`` library and writes its outputs atomically.

Run any stage as ``python -m stages.<name> [hydra overrides]``; ``dvc.yaml`` runs them the same way.
"""

import os

# OpenMP threads that spin while waiting lose 3-5x on a loaded 2-core machine (measured with the detector);
# passive waiting costs little when the machine is idle. Must be set before torch is first imported.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
