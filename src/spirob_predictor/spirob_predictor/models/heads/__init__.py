"""Generative heads p(z | c), one file per model type; which type is which head is
registered once, in spirob_predictor.variants.MODEL_TYPES."""
import importlib

from ...variants import MODEL_TYPES
from .base import GenerativeHead, source_noise
from .cvae import CVAEHead
from .diffusion import DiffusionHead
from .flow import FlowHead


def _head_class(path: str) -> type[GenerativeHead]:
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


#: model.type -> builder(model_config, target_dim) -> head; the shared ModelConfig fields
#: head_hidden / head_layers / time_embed_dim size every head (CVAE: each of its three nets).
HEADS = {t.name: _head_class(t.head).from_config for t in MODEL_TYPES if t.head is not None}

__all__ = ["GenerativeHead", "FlowHead", "CVAEHead", "DiffusionHead", "HEADS", "source_noise"]
