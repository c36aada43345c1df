"""Artifact formats and the results layout: what one stage writes and the next one reads.

``layout`` says where each artifact of a dataset lives (``pipeline.layout``); ``atomic`` writes files and folders
so that nobody sees them half-written and two runs into one folder serialize; ``rectified`` is the rectify stage's
artifact (images, records, pairs, folds, their identity); ``detections`` and ``alignments`` read the infer and
align stages' outputs and check that they were made from the current rectified artifact; ``metrics`` gathers each
method's mask and detector figures into one DVC metrics file. Every reader raises
``ArtifactError`` with one line naming the file and the problem.
"""

from landmarks.artifacts.errors import ArtifactError, require
from landmarks.artifacts.layout import Combination, Layout

__all__ = ["ArtifactError", "Combination", "Layout", "require"]
