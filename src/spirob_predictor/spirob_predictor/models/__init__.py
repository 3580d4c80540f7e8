"""Networks: history/condition encoders, generative heads, the transition model."""
from .transition import TransitionModel, build_head, count_parameters

__all__ = ["TransitionModel", "build_head", "count_parameters"]
