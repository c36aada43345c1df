"""Unsupervised landmark instance masks for VT&R images: Autodidact, OptFlow and Temporal (study, 3.1).

Every method implements ``base.MaskMethod``: ``plan(records) -> jobs`` and ``run(job, images, records) ->
MaskResult``; ``refine.combine_results`` merges the results of many jobs. Pure library: arrays in, arrays out.
This package imports nothing, so loading one method does not load the others (``landmarks.types.rle`` holds
the masks' run-length encoding).
"""
