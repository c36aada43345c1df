"""Unsupervised semantic landmarks for visual teach-and-repeat navigation.

A pure library: functions and classes take arrays and dataclasses and return them. File layout, configuration
and caching live in ``stages/``, ``conf/`` and ``dvc.yaml``.
"""

__version__ = "0.1.0"
