"""Shared helpers of the tests that train: the tiny training config (config/train/flow_tiny.yaml)
with per-test changes, and a Trainer that neither draws progress bars nor logs, so each test
file need not build its own path, config and quiet Trainer."""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING

from spirob_predictor.config import ExperimentConfig

if TYPE_CHECKING:
    from spirob_predictor.training.trainer import Trainer

TINY = Path(__file__).resolve().parents[2] / "config" / "train" / "flow_tiny.yaml"


def tiny_config(**sections: dict) -> ExperimentConfig:
    """flow_tiny.yaml with each section's fields replaced, e.g.
    ``tiny_config(train={"stage1_epochs": 1, "val_every": 5}, model={"history_encoder": "stream"})``.

    The sections are replaced together (dataclasses.replace), so each section's and the whole
    config's checks see the final values; an unknown section or field raises TypeError."""
    cfg = ExperimentConfig.load(TINY)
    if not sections:
        return cfg
    unknown = sorted(set(sections) - {f.name for f in dataclasses.fields(cfg)})
    if unknown:
        raise TypeError(f"ExperimentConfig has no sections {unknown}")
    return dataclasses.replace(cfg, **{name: dataclasses.replace(getattr(cfg, name), **changes)
                                       for name, changes in sections.items()})


def quiet_trainer(cfg: ExperimentConfig, data, out, **kwargs) -> Trainer:
    """Trainer(cfg, data, out) without progress bars, dropping log messages unless ``log`` is
    given; other keyword arguments (debug, resume) pass through. Trainer is imported here, at
    the call, so importing this module does not import the trainer."""
    from spirob_predictor.training.trainer import Trainer
    log = kwargs.pop("log", lambda _m: None)
    return Trainer(cfg, data, out, progress=False, log=log, **kwargs)
