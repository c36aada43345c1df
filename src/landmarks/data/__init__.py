"""Teach-and-repeat datasets: records, evaluation pairs, loaders, the synthetic world, rectification, splits."""

from landmarks.data.records import Dataset, ImageRecord, Pair, DataError

__all__ = ["Dataset", "ImageRecord", "Pair", "DataError"]
