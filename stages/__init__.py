"""Thin pipeline stages: each loads its inputs, calls the ``landmarks`` library and writes its outputs atomically.

Run any stage as ``python -m stages.<name> [hydra overrides]``; ``dvc.yaml`` runs them the same way.
"""
