"""Exponential moving average of the model's weights: what is validated and saved.

Why: the 5-s rollout quality of the last-iterate weights swings from epoch to epoch (the online
Flow's dev ES moved 28 -> 39 -> 36 -> 30 mm between consecutive stage-2 epochs and up to 170 mm
in stage 1), so selecting the best validation picks a lucky draw and the held-out score of the
pick varies from seed to seed. An average over the last epochs is a smoother function of the
training run (Polyak averaging, the EMA model of diffusion_policy and of most flow models).
"""
from __future__ import annotations

import torch
from torch import nn


def decay_for(epochs: float, steps_per_epoch: int) -> float:
    """The per-step decay whose time constant is ``epochs`` epochs (0: no averaging)."""
    if epochs <= 0:
        return 0.0
    return 1.0 - 1.0 / max(1.0, epochs * steps_per_epoch)


class WeightAverage:
    """The EMA of a model's floating-point parameters and buffers (others are copied)."""

    def __init__(self, model: nn.Module) -> None:
        self.average = {name: value.detach().clone() for name, value in model.state_dict().items()}

    @torch.no_grad()
    def restart(self, model: nn.Module) -> None:
        """Start again from the model's current weights (a new training stage)."""
        for name, value in model.state_dict().items():
            self.average[name].copy_(value)

    @torch.no_grad()
    def update(self, model: nn.Module, decay: float) -> None:
        for name, value in model.state_dict().items():
            average = self.average[name]
            if average.is_floating_point():
                average.lerp_(value.detach(), 1.0 - decay)
            else:
                average.copy_(value)

    def state_dict(self) -> dict[str, torch.Tensor]:
        return {name: value.clone() for name, value in self.average.items()}

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        missing = set(self.average) ^ set(state)
        if missing:
            raise KeyError(f"weight average: mismatched entries {sorted(missing)[:5]}")
        for name, value in state.items():
            self.average[name].copy_(value)
