"""Generative heads p(z | c); one file per model type, registered by config name."""
from .base import GenerativeHead, source_noise
from .flow import FlowHead

__all__ = ["GenerativeHead", "FlowHead", "source_noise"]
