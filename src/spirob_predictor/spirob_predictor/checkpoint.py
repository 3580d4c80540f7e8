"""The checkpoint: ONE file with everything needed to sample.

Keys: format, model_type, config (ExperimentConfig dict), state_dict (weights and the
normalizer's buffers; None for the physics-only model), dt, history_length, physics_params,
mechanics, robot (RobotDescription dict), fit (the physics fit report), train (run info).
Only plain Python values and tensors, so loading uses ``torch.load(weights_only=True)``.
"""
from __future__ import annotations

import os
import pickle
from pathlib import Path
from typing import Any

import torch

from spirob_description import NominalMechanics, RobotDescription

from .config import ExperimentConfig
from .data.normalizer import Normalizer
from .forecaster import GenerativeForecaster, PhysicsForecaster
from .models.transition import TransitionModel
from .physics.reference import PhysicsParams, PhysicsReference

FORMAT = "spirob_predictor.checkpoint/1"
_KEYS = ("format", "model_type", "config", "state_dict", "dt", "history_length", "physics_params", "mechanics",
         "robot", "fit", "train")


class CheckpointError(ValueError):
    """A checkpoint that is missing, unreadable, incomplete or for another robot."""


def save_checkpoint(path: str | Path, *, config: ExperimentConfig, state_dict: dict | None, dt: float,
                    history_length: int, physics_params: PhysicsParams, mechanics: NominalMechanics,
                    robot: RobotDescription, fit: dict | None = None, train: dict | None = None) -> Path:
    """Write atomically (temporary file, then rename) so a crash never leaves half a checkpoint."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"format": FORMAT, "model_type": config.model.type, "config": config.to_dict(),
               "state_dict": state_dict, "dt": float(dt), "history_length": int(history_length),
               "physics_params": physics_params.to_dict(), "mechanics": mechanics.to_dict(),
               "robot": robot.to_dict(), "fit": fit or {}, "train": train or {}}
    tmp = path.with_name(path.name + ".tmp")
    torch.save(payload, tmp)
    os.replace(tmp, path)
    return path


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint not found: {path}")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except (RuntimeError, EOFError, pickle.UnpicklingError, ValueError, OSError) as err:
        raise CheckpointError(f"checkpoint {path} is corrupt or not a checkpoint: {type(err).__name__}: "
                              f"{str(err).splitlines()[0] if str(err) else ''}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {path}: not a {FORMAT} file")
    missing = [k for k in _KEYS if k not in data]
    if missing:
        raise CheckpointError(f"checkpoint {path}: lacks {missing}")
    return data


def _as_robot(robot: RobotDescription | str | Path) -> RobotDescription:
    if isinstance(robot, RobotDescription):
        return robot
    path = Path(robot)
    if path.is_dir():
        # A dataset root or one of its splits.
        candidates = [path / "robot.yaml", path.parent / "robot.yaml"]
        path = next((c for c in candidates if c.is_file()), candidates[0])
    try:
        return RobotDescription.load_yaml(path)
    except (OSError, ValueError, TypeError) as err:
        raise CheckpointError(f"cannot read the data's robot description {path}: {err}") from None


def check_robot(checkpoint_robot: RobotDescription, data_robot: RobotDescription | str | Path, where: str = "") -> None:
    """Refuse to apply a checkpoint to data of another robot (names, geometry or limits)."""
    other = _as_robot(data_robot)
    if not checkpoint_robot.matches(other):
        detail = ("joint names differ" if checkpoint_robot.joint_names != other.joint_names
                  else "link geometry or joint limits differ")
        raise CheckpointError(f"checkpoint {where} was trained for another robot than the data's robot.yaml ({detail})")


def load_forecaster(path: str | Path, robot: RobotDescription | str | Path | None = None):
    """The Forecaster stored in ``path`` ("flow" | "cvae" | "diffusion" -> GenerativeForecaster,
    "physics" -> PhysicsForecaster). With ``robot`` (a description, a robot.yaml, or a dataset
    or split folder), refuse a checkpoint trained for a different robot."""
    data = read_checkpoint(path)
    try:
        config = ExperimentConfig.from_dict(data["config"], f"checkpoint {path} config")
        ckpt_robot = RobotDescription.from_dict(data["robot"])
        mechanics = NominalMechanics.from_dict(data["mechanics"])
        params = PhysicsParams.from_dict(data["physics_params"])
    except (ValueError, TypeError) as err:
        raise CheckpointError(f"checkpoint {path}: invalid content: {err}") from None
    if robot is not None:
        check_robot(ckpt_robot, robot, str(path))
    physics = PhysicsReference(ckpt_robot, mechanics, params, substeps=config.physics.substeps,
                               armature_kgm2=config.physics.armature_kgm2)
    dt, history_length = float(data["dt"]), int(data["history_length"])
    if data["model_type"] == "physics":
        return PhysicsForecaster(physics, dt, history_length, ckpt_robot)
    model = TransitionModel(config.model, Normalizer(ckpt_robot.n_joints), torch.as_tensor(ckpt_robot.lower),
                            torch.as_tensor(ckpt_robot.upper))
    try:
        model.load_state_dict(data["state_dict"])
    except (RuntimeError, TypeError, AttributeError) as err:
        raise CheckpointError(f"checkpoint {path}: weights do not fit its model config: "
                              f"{str(err).splitlines()[0]}") from None
    return GenerativeForecaster(model, physics, dt, history_length, ckpt_robot, config.sampling, data["model_type"])
