"""Placeholder, replaced when the infer stage lands."""


def load_detections(path, rect):
    raise NotImplementedError
