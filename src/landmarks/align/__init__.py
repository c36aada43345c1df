"""Aligners: turn two images (and their landmark detections) into the horizontal shift gt = x(query) - x(map).

One module per aligner, each a class configured by keyword arguments and called as
``aligner(map_img, query_img, map_det, query_det) -> Alignment`` (``base``):

    sift.SiftAligner                 SIFT baseline (whole image; the study's setting: conf/aligner/sift_study.yaml)
    sift_masked.SiftMaskedAligner    F   SIFT with keypoints only inside the detections
    template.TemplateAligner         T   query detections as masked templates searched in the map image
    conv.ConvAligner                 S   union masks cross-correlated horizontally
    conv_colour.ConvColourAligner    SC  masked grayscale images, zero-normalised cross-correlation
    position.PositionAligner         P   Hungarian assignment of detection centroids
    mean_colour.MeanColourAligner    C   mean RGB descriptor matching
    colour_hist.ColourHistAligner    CH  grayscale histogram descriptor matching
    fused.FusedAligner                   a landmark aligner's coarse shift refined by SIFT votes in a window
    steered.SteeredAligner               SIFT votes weighted by the landmarks (matches between corresponding detections)

Shared pieces: ``voting`` (histogram voting), ``matching`` (nearest neighbour / cross-check / ratio rules),
``regions`` (union masks, centroids, pixel scaling, ``DetectionAligner``: the base of the detection aligners).
"""

from landmarks.align.base import Aligner, Alignment

__all__ = ["Aligner", "Alignment"]
