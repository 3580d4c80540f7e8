"""The one registry of models: the model types (`model.type`: a generative head, or the
physics reference alone) and the variants of the paper's comparison (what `make reproduce`
trains, which tables show them, and their labels).

A variant's definition is its training config `config/train/<name>.yaml`; an ablation's file is
its base config plus the one ablated input (`base: flow.yaml` and a single override), and that
override is read from the file wherever it is needed (the quick run's tiny configs, the budget
check), so it is stated once.

Adding a model: its head file in `models/heads/` (a GenerativeHead with `from_config`), its
config (and `_tiny` config for the quick run), and here one ModelType and one Variant.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

ROLES = ("model", "ablation", "online", "reference")


@dataclass(frozen=True)
class ModelType:
    """Args:
        name: the `model.type` value of a config.
        head: "module:Class" of its GenerativeHead (built by `Class.from_config(model_cfg,
            dim)`, imported only when a model is built); None for the physics reference alone.
    """

    name: str
    head: str | None


MODEL_TYPES: tuple[ModelType, ...] = (
    ModelType("flow", "spirob_predictor.models.heads.flow:FlowHead"),
    ModelType("cvae", "spirob_predictor.models.heads.cvae:CVAEHead"),
    ModelType("diffusion", "spirob_predictor.models.heads.diffusion:DiffusionHead"),
    ModelType("physics", None),
)


@dataclass(frozen=True)
class Variant:
    """Args:
        name: config file stem (`config/train/<name>.yaml`) and results folder prefix.
        label: its row label in the tables.
        role: "model" (the compared models: Tables II, III, V, trained by reproduce),
            "ablation" (Table IV beside full conditioning, trained by reproduce), "online"
            (the node's compact model, held-out table only) or "reference" (the physics
            reference alone, scored from a trained checkpoint's fit).
    """

    name: str
    label: str
    role: str

    def __post_init__(self) -> None:
        if self.role not in ROLES:
            raise ValueError(f"variant {self.name}: role must be one of {ROLES}, got {self.role!r}")


VARIANTS: tuple[Variant, ...] = (
    Variant("cvae", "CVAE", "model"),
    Variant("diffusion", "Diffusion", "model"),
    Variant("flow", "Flow", "model"),
    Variant("flow_short_history", "Short history", "ablation"),
    Variant("flow_no_physics", "Without physics", "ablation"),
    Variant("flow_online", "Online Flow (shipped, its own sampling)", "online"),
    Variant("flow_online_steps40", "Online Flow, 40 Euler steps", "online"),
    Variant("physics", "Physics reference (deterministic)", "reference"),
)
LABELS: dict[str, str] = {v.name: v.label for v in VARIANTS}


def names(*roles: str) -> tuple[str, ...]:
    """Variant names of the given roles, in registry order."""
    unknown = set(roles) - set(ROLES)
    if unknown:
        raise ValueError(f"unknown roles {sorted(unknown)}; known {ROLES}")
    return tuple(v.name for v in VARIANTS if v.role in roles)


#: What `make reproduce` trains, in order.
TRAINED: tuple[str, ...] = names("model", "ablation")


def ablation_of(config_file: str | Path) -> tuple[str, dict]:
    """(base config stem, overrides) of an ablation's config file: the keys it states besides
    `base` and `name`, i.e. the one ablated input."""
    path = Path(config_file)
    data = yaml.safe_load(path.read_text()) or {}
    base = data.pop("base", None)
    data.pop("name", None)
    if base is None:
        raise ValueError(f"{path}: an ablation config names its base config (base: <file>.yaml)")
    return Path(str(base)).stem, data
