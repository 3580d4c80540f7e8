"""The checkpoint: ONE file with everything needed to sample.

Keys: format, model_type, config (ExperimentConfig dict), state_dict (weights and the
normalizer's buffers; None for the physics-only model), dt, history_length, physics_params,
mechanics, robot (RobotDescription dict), fit (the physics fit report), train (run info).
Only plain Python values and tensors, so loading uses ``torch.load(weights_only=True)``.

An ensemble checkpoint (model_type "ensemble", ``save_ensemble``) holds the same keys, taken
from its first member (config, hence config["sampling"], physics, robot), no state_dict, and
``members``: the complete payloads of its member checkpoints (each sampled with its own
weights and its own fitted physics reference).
"""
from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import pickle
from pathlib import Path
from typing import Any

import torch

from spirob_description import NominalMechanics, RobotDescription

from .config import ConfigError, ExperimentConfig, SamplingConfig, check_source_correlation
from .data.dataset import DatasetError, load_dataset
from .data.normalizer import Normalizer
from .forecaster import EnsembleForecaster, GenerativeForecaster, PhysicsForecaster, check_member_weights
from .models.transition import TransitionModel, limits_covering
from .physics.reference import PhysicsParams, PhysicsReference

FORMAT = "spirob_predictor.checkpoint/1"
_KEYS = ("format", "model_type", "config", "state_dict", "dt", "history_length", "physics_params", "mechanics",
         "robot", "fit", "train")


class CheckpointError(ValueError):
    """A checkpoint that is missing, unreadable, incomplete or for another robot."""


def write_checkpoint(payload: dict, path: str | Path) -> Path:
    """Write a checkpoint payload (what read_checkpoint returns, possibly edited) atomically: a
    temporary file, then a rename, so a crash never leaves half a checkpoint."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save(payload, tmp)
    os.replace(tmp, path)
    return path


def save_checkpoint(path: str | Path, *, config: ExperimentConfig, state_dict: dict | None, dt: float,
                    history_length: int, physics_params: PhysicsParams, mechanics: NominalMechanics,
                    robot: RobotDescription, fit: dict | None = None, train: dict | None = None) -> Path:
    """One model's checkpoint, written atomically."""
    payload = {"format": FORMAT, "model_type": config.model.type, "config": config.to_dict(),
               "state_dict": state_dict, "dt": float(dt), "history_length": int(history_length),
               "physics_params": physics_params.to_dict(), "mechanics": mechanics.to_dict(),
               "robot": robot.to_dict(), "fit": fit or {}, "train": train or {}}
    return write_checkpoint(payload, path)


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
    if data["model_type"] == "ensemble":
        members = data.get("members")
        if not isinstance(members, list) or len(members) < 2:
            raise CheckpointError(f"checkpoint {path}: an ensemble needs a list of at least 2 members")
        for i, member in enumerate(members):
            lacking = [k for k in _KEYS if not isinstance(member, dict) or k not in member]
            if lacking or member.get("model_type") == "ensemble":
                raise CheckpointError(f"checkpoint {path}: ensemble member {i} is not a model checkpoint"
                                      + (f" (lacks {lacking})" if lacking else ""))
        try:
            check_member_weights(data.get("member_weights"), len(members))
        except (ValueError, TypeError) as err:
            raise CheckpointError(f"checkpoint {path}: {err}") from None
    return data


def _same_description(a: Any, b: Any, rtol: float = 1e-9) -> bool:
    """Equal, floats to ``rtol``: the robot description and mechanics a dataset derives from the
    geometry differ in the last bits between hosts (another libm), not between datasets."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same_description(a[k], b[k], rtol) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same_description(x, y, rtol) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return isinstance(a, (int, float)) and isinstance(b, (int, float)) and math.isclose(a, b, rel_tol=rtol)
    return a == b


def _without_seed(config: dict) -> dict:
    """What members of one ensemble share: the config but its name, train.seed and sampling.bf16
    (inference only: training runs float32 whatever it says, so a member written out of a bf16
    bundle with --member joins members trained from the same config). Compared with every
    default filled in, so a member saved before a config key existed joins one saved after."""
    try:
        config = ExperimentConfig.from_dict(config, "member config").to_dict()
    except ConfigError as err:
        raise CheckpointError(str(err)) from None
    return {**config, "name": None, "train": {**config["train"], "seed": None},
            "sampling": {**config.get("sampling", {}), "bf16": None}}


def save_ensemble(path: str | Path, members: list[str | Path], sampling: dict | None = None,
                  weights: list[float] | None = None, across_configs: bool = False,
                  limits_from: str | Path | None = None) -> Path:
    """One checkpoint holding ``members`` (checkpoint files of one config and one dataset,
    trained from different seeds) as an EnsembleForecaster; refuses anything else. With
    ``across_configs`` the members may come from different training configs (a mixture of two
    recipes' bundles), still of one model type and one dataset and with one sampling config,
    since the ensemble samples all its members alike; recorded as train["across_configs"], and
    a re-bundle of such a file keeps it. ``sampling``
    (e.g. {"bf16": True}) replaces those keys of config["sampling"], the bundle's and every
    member's alike (the node's default sampling; the weights are the members' own), and is
    recorded under train["sampling"]. ``weights``: the members' shares of the K samples
    (member_weights; None: equal). One ensemble file as ``members``: its members re-bundled
    with ``sampling`` and ``weights`` (a shipped bundle given other default sampling without its
    member files; their record, and their weights unless given, are kept, and
    train["rebundled_from"] names the file, and that file's own rebundled_from within it; a
    projection_limits_from of the file is kept with the limits). ``limits_from``: a dataset folder whose training split's
    joint range the members' projection is widened to (``with_data_limits``)."""
    rebundled, carried = None, {}
    if len(members) == 1 and Path(members[0]).is_file():
        data = read_checkpoint(members[0])
        if data["model_type"] == "ensemble":
            earlier = data["train"]
            rebundled = {"checkpoint": str(members[0]),
                         "sha256": hashlib.sha256(Path(members[0]).read_bytes()).hexdigest()[:16],
                         **({"rebundled_from": earlier["rebundled_from"]} if "rebundled_from" in earlier else {})}
            carried = {k: earlier[k] for k in ("projection_limits_from",) if k in earlier}
            sampling = {**earlier.get("sampling", {}), **(sampling or {})}
            names = [f"{members[0]} member {i}" for i in range(len(data["members"]))]
            payloads, sources = data["members"], earlier["members"]
            weights = data.get("member_weights") if weights is None else weights
            across_configs = across_configs or bool(earlier.get("across_configs"))
    if rebundled is None:
        if len(members) < 2:
            raise CheckpointError(f"an ensemble needs at least 2 member checkpoints, got {len(members)}")
        names, payloads = [str(m) for m in members], [read_checkpoint(m) for m in members]
        sources = [{"checkpoint": str(m), "sha256": hashlib.sha256(Path(m).read_bytes()).hexdigest()[:16],
                    "config": data["config"].get("name"), "seed": data["config"]["train"]["seed"],
                    **{k: data["train"].get(k) for k in ("epoch", "dev_es_mm", "minutes")}}
                   for m, data in zip(members, payloads)]
    first = payloads[0]
    for m, data in zip(names[1:], payloads[1:]):
        if data["model_type"] in ("ensemble", "physics") or data["model_type"] != first["model_type"]:
            raise CheckpointError(f"{m}: a {data['model_type']} checkpoint cannot join a {first['model_type']} ensemble")
        if across_configs:
            if _without_seed(data["config"])["sampling"] != _without_seed(first["config"])["sampling"]:
                raise CheckpointError(f"{m}: another sampling config than {names[0]} (an ensemble samples its "
                                      "members alike)")
        elif _without_seed(data["config"]) != _without_seed(first["config"]):
            raise CheckpointError(f"{m}: another config than {names[0]} (members differ only in train.seed; "
                                  "--across-configs bundles members of different configs)")
        for key in ("dt", "history_length", "robot", "mechanics"):  # physics_params: each member keeps its own fit
            if not _same_description(data[key], first[key]):
                raise CheckpointError(f"{m}: another {key} than {names[0]} (members come from one dataset)")
    if first["model_type"] in ("ensemble", "physics"):
        raise CheckpointError(f"{names[0]}: a {first['model_type']} checkpoint cannot be an ensemble member")
    if sampling:
        try:
            merged = SamplingConfig(**{**first["config"]["sampling"], **sampling})
        except (TypeError, ValueError) as err:
            raise CheckpointError(f"sampling {sampling}: {err}") from None
        check_source_correlation(merged.source_correlation, merged.truncate, CheckpointError, first["model_type"])
        for data in payloads:
            data["config"] = {**data["config"], "sampling": dataclasses.asdict(merged)}
    try:
        weights = None if weights is None else list(check_member_weights(weights, len(payloads)))
    except ValueError as err:
        raise CheckpointError(str(err)) from None
    payload = {**{k: first[k] for k in _KEYS}, "model_type": "ensemble", "state_dict": None,
               **({"member_weights": weights} if weights is not None else {}),
               "train": {"members": sources, **({"sampling": dict(sampling)} if sampling else {}),
                         **({"across_configs": True} if across_configs else {}),
                         **({"rebundled_from": rebundled} if rebundled else {}), **carried},
               "members": payloads}
    if limits_from is not None:
        robot = RobotDescription.from_dict(first["robot"])
        payload = with_data_limits(payload, training_configurations(limits_from, robot))
        payload["train"]["projection_limits_from"] = str(limits_from)
    return write_checkpoint(payload, path)


def training_configurations(dataset: str | Path, robot: RobotDescription) -> torch.Tensor:
    """Every joint configuration [T, n] of ``dataset``'s training split, refused for another robot."""
    try:
        check_robot(robot, dataset, f"dataset {dataset}")
        train = load_dataset(dataset, ("train",)).splits["train"]
    except CheckpointError:
        raise
    except (DatasetError, FileNotFoundError, ValueError) as err:
        raise CheckpointError(f"joint limits from {dataset}: {err}") from None
    return torch.cat([torch.as_tensor(e.q, dtype=torch.float32) for e in train])


def with_data_limits(payload: dict, q_train) -> dict:
    """A checkpoint payload (read_checkpoint's) whose eq.-12 projection covers q_train [T, n], the
    joint range of its training split (model.projection_limits "data", what the trainer stores for
    it), nothing else changed; an ensemble's members alike. Refuses a physics checkpoint and one
    whose limits are not the nominal ones."""
    if payload["model_type"] == "physics":
        raise CheckpointError("a physics checkpoint has no projection of its own")
    if payload["model_type"] == "ensemble":
        members = [with_data_limits(m, q_train) for m in payload["members"]]
        return {**payload, "members": members, "config": members[0]["config"]}
    model = payload["config"]["model"]
    if model.get("projection_limits", "nominal") != "nominal":
        raise CheckpointError(f"checkpoint already projects onto {model['projection_limits']!r} limits")
    robot = RobotDescription.from_dict(payload["robot"])
    try:
        lower, upper = limits_covering(torch.as_tensor(robot.lower), torch.as_tensor(robot.upper), q_train)
    except (ValueError, RuntimeError) as err:
        raise CheckpointError(f"joint limits from data: {err}") from None
    return {**payload, "state_dict": {**payload["state_dict"], "lower": lower, "upper": upper},
            "config": {**payload["config"], "model": {**model, "projection_limits": "data"}}}


def extract_member(path: str | Path, bundle: str | Path, index: int) -> Path:
    """Member ``index`` (from 0, in member order) of the ensemble file ``bundle`` as a checkpoint
    of its own at ``path``: to score or run one member of a shipped file whose member files are
    not at hand. Its config (sampling included) is as the bundle gave it; train["extracted_from"]
    names the bundle, its hash and the index. CheckpointError for a file that is no ensemble or
    an index it has not."""
    data = read_checkpoint(bundle)
    if data["model_type"] != "ensemble":
        raise CheckpointError(f"{bundle}: a {data['model_type']} checkpoint, not an ensemble: it has no members")
    members = data["members"]
    if not (isinstance(index, int) and 0 <= index < len(members)):
        raise CheckpointError(f"{bundle}: no member {index}; it has {len(members)} (0 to {len(members) - 1})")
    member = members[index]
    member["train"] = {**member["train"], "extracted_from": {
        "checkpoint": str(bundle), "sha256": hashlib.sha256(Path(bundle).read_bytes()).hexdigest()[:16],
        "member": index}}
    return write_checkpoint(member, path)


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
    "physics" -> PhysicsForecaster, "ensemble" -> EnsembleForecaster). With ``robot`` (a
    description, a robot.yaml, or a dataset or split folder), refuse a checkpoint trained for a
    different robot."""
    data = read_checkpoint(path)
    if data["model_type"] == "ensemble":
        members = [_forecaster(member, f"{path} member {i}", robot) for i, member in enumerate(data["members"])]
        try:
            return EnsembleForecaster(members, data.get("member_weights"))
        except ValueError as err:
            raise CheckpointError(f"checkpoint {path}: {err}") from None
    return _forecaster(data, str(path), robot)


def _forecaster(data: dict, path: str, robot: RobotDescription | str | Path | None):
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
