"""Generative heads p(z | c); one file per model type, registered by config name."""
from .base import GenerativeHead, source_noise
from .cvae import CVAEHead
from .diffusion import DiffusionHead
from .flow import FlowHead

#: model.type -> builder(model_config, target_dim) -> head; the shared ModelConfig fields
#: head_hidden / head_layers / time_embed_dim size every head (CVAE: each of its three nets).
HEADS = {
    "flow": lambda cfg, dim: FlowHead(dim, cfg.cond_dim, cfg.head_hidden, cfg.head_layers, cfg.time_embed_dim),
    "cvae": lambda cfg, dim: CVAEHead(dim, cfg.cond_dim, cfg.head_hidden, cfg.head_layers),
    "diffusion": lambda cfg, dim: DiffusionHead(dim, cfg.cond_dim, cfg.head_hidden, cfg.head_layers,
                                                cfg.time_embed_dim),
}

__all__ = ["GenerativeHead", "FlowHead", "CVAEHead", "DiffusionHead", "HEADS", "source_noise"]
