"""Unsupervised landmark instance masks for VT&R images: Autodidact, OptFlow and Temporal (study, 3.1).

Every method implements ``base.MaskMethod``: ``plan(records) -> jobs`` and ``run(job, images, records) ->
MaskResult``; ``refine.combine_results`` merges the results of many jobs. Pure library: arrays in, arrays out.
"""

from landmarks.masks.autodidact import AutodidactMasks
from landmarks.masks.base import MaskJob, MaskMethod, MaskResult, unplanned
from landmarks.masks.optflow import OptFlowMasks
from landmarks.masks.refine import Refinement, combine_results, deduplicate
from landmarks.masks.temporal import TemporalMasks

__all__ = [
    "AutodidactMasks",
    "MaskJob",
    "MaskMethod",
    "MaskResult",
    "OptFlowMasks",
    "Refinement",
    "TemporalMasks",
    "combine_results",
    "deduplicate",
    "unplanned",
]
