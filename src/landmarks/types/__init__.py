"""Leaf types every room shares, importing no other room: ``Detections`` (what the detector produces and every
landmark aligner consumes), its COCO run-length encoding (``rle``) and ``Runs`` (every combination's estimates
over the training seeds, what the alignment files are read into and the statistics consume)."""
