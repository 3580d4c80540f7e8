"""Bags to training samples and the normalizer fitted on the training split."""
from .dataset import Dataset, DatasetError, Execution, TransitionSet, load_dataset, load_split
from .normalizer import Normalizer

__all__ = ["Dataset", "DatasetError", "Execution", "TransitionSet", "load_dataset", "load_split", "Normalizer"]
