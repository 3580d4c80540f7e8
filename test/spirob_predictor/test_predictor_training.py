"""End to end on generated bags: spirob-train (tiny config) -> checkpoint -> Forecaster;
refusals of bad bags and mismatched checkpoints; reproducibility, resume and DDP sync."""
from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from spirob_description import NominalMechanics, default_robot
from spirob_msgs_py.bags import write_execution_bag
from spirob_predictor.checkpoint import CheckpointError, load_forecaster, read_checkpoint
from spirob_predictor.config import ExperimentConfig
from spirob_predictor.data.dataset import DatasetError, TransitionSet, load_dataset, load_split
from spirob_predictor.forecaster import Forecaster, GenerativeForecaster, PhysicsForecaster
from spirob_predictor.training.cli import main as train_main
from spirob_predictor.training.trainer import state_path_for

from conftest import synthetic_execution
from training_support import TINY, quiet_trainer, tiny_config


@pytest.fixture(scope="module")
def tiny_checkpoint(synthetic_dataset, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tiny") / "not_yet" / "flow_tiny.pt"  # --out's folder is created
    rc = train_main(["--config", str(TINY), "--data", str(synthetic_dataset), "--out", str(out), "--debug",
                     "--no-progress"])
    assert rc == 0 and out.is_file()
    return out


def _test_history(root: Path, length: int):
    test = TransitionSet(load_dataset(root, ("test",)).splits["test"], length, "test")
    rows = test.window_starts(12)[:3]
    return test.window(rows, 12)


def test_tiny_model_trains_and_samples_end_to_end(tiny_checkpoint, synthetic_dataset):
    fc = load_forecaster(tiny_checkpoint, robot=synthetic_dataset)
    assert isinstance(fc, GenerativeForecaster) and isinstance(fc, Forecaster)
    data = read_checkpoint(tiny_checkpoint)
    assert data["dt"] == pytest.approx(1 / 60, rel=1e-3) and data["history_length"] == fc.history_length == 6
    assert data["state_dict"]["normalizer.delta_std"].shape == (23,) and data["train"]["minutes"] >= 0
    q_hist, u_hist, u_future, q_future = _test_history(synthetic_dataset, fc.history_length)
    gen = torch.Generator().manual_seed(0)
    one = fc.one_step(q_hist, u_hist, u_future[:, 0], 5, generator=gen)
    assert one.shape == (5, 3, 23) and torch.isfinite(one).all()
    roll = fc.rollout(q_hist[0], u_hist[0], u_future[0], 4, generator=torch.Generator().manual_seed(1))
    assert roll.shape == (4, 12, 23) and torch.isfinite(roll).all()
    lower, upper = torch.as_tensor(fc.robot.lower, dtype=torch.float32), torch.as_tensor(fc.robot.upper, dtype=torch.float32)
    assert (roll >= lower).all() and (roll <= upper).all()
    assert (roll[0] - roll[1]).abs().max() > 0  # each trajectory samples its own path
    again = fc.rollout(q_hist[0], u_hist[0], u_future[0], 4, generator=torch.Generator().manual_seed(1))
    assert torch.equal(roll, again)
    for solver in ("euler", "midpoint"):
        out = fc.rollout(q_hist[0], u_hist[0], u_future[0, :2], 2, steps=3, solver=solver, truncate=True)
        assert out.shape == (2, 2, 23) and torch.isfinite(out).all()
    with pytest.raises(ValueError, match="q_hist"):
        fc.one_step(q_hist[:, 1:], u_hist, u_future[:, 0], 2)


def test_physics_only_checkpoint_is_deterministic(synthetic_dataset, tmp_path):
    cfg = yaml.safe_load(TINY.read_text())
    cfg["model"] = {"type": "physics"}
    path = tmp_path / "physics.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = tmp_path / "physics.pt"
    assert train_main(["--config", str(path), "--data", str(synthetic_dataset), "--out", str(out), "--no-progress"]) == 0
    fc = load_forecaster(out)
    assert isinstance(fc, PhysicsForecaster)
    q_hist, u_hist, u_future, q_future = _test_history(synthetic_dataset, fc.history_length)
    roll = fc.rollout(q_hist[0], u_hist[0], u_future[0], 3)
    assert roll.shape == (3, 12, 23) and torch.equal(roll[0], roll[2])
    # One trajectory per history: each history's own rollout.
    each = fc.rollout_each(q_hist, u_hist, u_future[0])
    assert each.shape == (q_hist.shape[0], 12, 23) and torch.equal(each[0], roll[0])
    assert all(torch.allclose(each[b], fc.rollout(q_hist[b], u_hist[b], u_future[0], 1)[0])
               for b in range(q_hist.shape[0]))
    # The reference follows the recorded motion far better than standing still.
    err = (roll[0] - q_future[0]).abs().mean()
    still = (q_hist[0, -1] - q_future[0]).abs().mean()
    assert err < 0.5 * still


def _write_bad(root: Path, kind: str) -> Path:
    root.mkdir(parents=True)
    default_robot().save_yaml(root / "robot.yaml")
    rng = np.random.default_rng(5)
    t, q, u = synthetic_execution(rng, steps=40)
    names = None
    if kind == "irregular":
        t = t.copy()
        t[20:] += 0.004  # one interval 24% long
    if kind == "names":
        names = [f"joint_{i}" for i in range(1, 23)] + ["elbow"]
    write_execution_bag(root / "train" / "exec_000", t, q, u, names=names)
    return root


@pytest.mark.parametrize("kind, message", [("irregular", "irregular sampling"), ("names", "elbow")])
def test_bad_bags_are_refused(tmp_path, kind, message, capsys):
    root = _write_bad(tmp_path / kind, kind)
    with pytest.raises(DatasetError, match=message):
        load_split(root / "train", default_robot())
    rc = train_main(["--config", str(TINY), "--data", str(root), "--out", str(tmp_path / "x.pt"), "--no-progress"])
    assert rc == 2 and message in capsys.readouterr().err


def test_checkpoint_refusals(tiny_checkpoint, tmp_path):
    with pytest.raises(CheckpointError, match="not found"):
        load_forecaster(tmp_path / "missing.pt")
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(tiny_checkpoint.read_bytes()[:1000])
    with pytest.raises(CheckpointError, match="corrupt"):
        load_forecaster(corrupt)
    other = tmp_path / "other_robot"
    other.mkdir()
    robot = default_robot().to_dict()
    robot["link_lengths_m"] = [x * 1.1 for x in robot["link_lengths_m"]]
    (other / "robot.yaml").write_text(yaml.safe_dump(robot))
    with pytest.raises(CheckpointError, match="another robot"):
        load_forecaster(tiny_checkpoint, robot=other)


def _weights(path: Path) -> dict:
    return torch.load(path, map_location="cpu", weights_only=True)["model"]


def test_fixed_seed_reproduces_and_resume_continues_exactly(synthetic_dataset, tmp_path):
    cfg = tiny_config()
    full = quiet_trainer(cfg, synthetic_dataset, tmp_path / "full.pt")
    full.run()
    first = quiet_trainer(cfg, synthetic_dataset, tmp_path / "part.pt")
    first.run(max_epochs=3)  # stops inside stage 2, after lambda_geo calibration
    assert not (tmp_path / "part.pt").is_file() or read_checkpoint(tmp_path / "part.pt")["train"].get("epoch", 0) <= 3
    resumed = quiet_trainer(cfg, synthetic_dataset, tmp_path / "part.pt", resume=True)
    assert resumed.epoch == 3
    resumed.run()
    a, b = _weights(state_path_for(tmp_path / "full.pt")), _weights(state_path_for(tmp_path / "part.pt"))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert full.lambda_geo == resumed.lambda_geo and full.best_val == resumed.best_val
    # --resume refuses a state written with other nominal mechanics values (the config only
    # names the file) ...
    mechanics = tmp_path / "mechanics.yaml"
    mechanics.write_text(yaml.safe_dump({**NominalMechanics.load().to_dict(), "surface_friction": 0.3}))
    shutil.copy(state_path_for(tmp_path / "part.pt"), state_path_for(tmp_path / "moved.pt"))
    state = torch.load(state_path_for(tmp_path / "moved.pt"), weights_only=True)
    state["config"]["physics"]["mechanics"] = str(mechanics)
    torch.save(state, state_path_for(tmp_path / "moved.pt"))
    other = ExperimentConfig.from_dict(state["config"])
    with pytest.raises(ValueError, match="other nominal mechanics"):
        quiet_trainer(other, synthetic_dataset, tmp_path / "moved.pt", resume=True)
    # ... and a state written under another config.
    cfg.train.lr *= 2
    with pytest.raises(ValueError, match="another config"):
        quiet_trainer(cfg, synthetic_dataset, tmp_path / "part.pt", resume=True)


DDP_SCRIPT = """
import sys, torch
torch.set_num_threads(1)
from spirob_predictor.config import ExperimentConfig
from spirob_predictor.training.trainer import Trainer
cfg, data, out = ExperimentConfig.load(sys.argv[1]), sys.argv[2], sys.argv[3]
trainer = Trainer(cfg, data, out + "/flow.pt", debug=True, progress=False)
initial = {k: v.clone() for k, v in trainer.model.state_dict().items()}
trainer.run()
torch.save({"initial": initial, "final": trainer.model.state_dict(), "world": trainer.dist.world},
           f"{out}/rank{trainer.dist.rank}.pt")
trainer.dist.close()
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow  # tens of seconds: out of make test-fast, in make test
def test_data_parallel_ranks_stay_in_sync(synthetic_dataset, tmp_path):
    script = tmp_path / "ddp_train.py"
    script.write_text(DDP_SCRIPT)
    env = {**os.environ, "MASTER_ADDR": "127.0.0.1", "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nnodes", "1", "--nproc_per_node", "2",
           "--master_addr", "127.0.0.1", "--master_port", str(_free_port()), str(script), str(TINY),
           str(synthetic_dataset), str(tmp_path)]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-3000:]
    r0, r1 = (torch.load(tmp_path / f"rank{r}.pt", weights_only=True) for r in (0, 1))
    assert r0["world"] == r1["world"] == 2
    assert all(torch.equal(r0["final"][k], r1["final"][k]) for k in r0["final"])
    assert any(not torch.equal(r0["final"][k], r0["initial"][k]) for k in r0["final"])
    assert (tmp_path / "flow.pt").is_file()


def _rollout_case(tiny_checkpoint, synthetic_dataset, horizon: int = 6):
    fc = load_forecaster(tiny_checkpoint, robot=synthetic_dataset)
    q_hist, u_hist, u_future, _ = _test_history(synthetic_dataset, fc.history_length)
    return fc, q_hist[:2], u_hist[:2], u_future[:2, :horizon]


@pytest.mark.parametrize("block", [1, 2])
def test_rollout_grad_block_keeps_values_and_cuts_the_input_chain(tiny_checkpoint, synthetic_dataset, block):
    from spirob_predictor.forecaster import recursive_rollout

    fc, q_hist, u_hist, u_future = _rollout_case(tiny_checkpoint, synthetic_dataset)
    model = fc.model.train()

    def run(grad_block):
        q0 = q_hist.clone().requires_grad_(True)
        out = recursive_rollout(model, fc.physics, fc.dt, q0, u_hist, u_future, 2, torch.Generator().manual_seed(3),
                                steps=2, grad_block=grad_block)
        return q0, out

    q0, full = run(None)
    q1, cut = run(block)
    assert torch.allclose(full, cut, atol=1e-6)  # truncation changes gradients, never values
    j = block + 1  # an increment computed after the first block boundary
    free = ((cut[:, :, j - 1:j + 1] > fc.model.lower) & (cut[:, :, j - 1:j + 1] < fc.model.upper)).all()
    assert free  # no joint at a limit: the additive path is the identity
    inc_full = torch.autograd.grad((full[:, :, j] - full[:, :, j - 1]).sum(), q0, retain_graph=True)[0]
    inc_cut = torch.autograd.grad((cut[:, :, j] - cut[:, :, j - 1]).sum(), q1, retain_graph=True)[0]
    assert inc_full.abs().sum() > 0 and inc_cut.abs().sum() == 0  # the increment no longer sees the first history
    # ... while every position keeps its gradient to earlier increments (and so to the history).
    pos_cut = torch.autograd.grad(cut[:, :, -1].sum(), q1)[0]
    assert pos_cut[:, -1].abs().sum() > 0
    params = [p for p in model.parameters() if p.requires_grad]
    grads = torch.autograd.grad(run(block)[1][:, :, -1].pow(2).sum(), params, allow_unused=True)
    assert any(g is not None and g.abs().sum() > 0 for g in grads)


def test_physics_increment_is_outside_the_graph(tiny_checkpoint, synthetic_dataset):
    """The reference increment q_phys - q_t enters as a constant: the rollout's gradient with
    respect to the history is the same as when the condition's input is detached by hand."""
    from spirob_predictor.forecaster import physics_condition

    fc, q_hist, u_hist, u_future = _rollout_case(tiny_checkpoint, synthetic_dataset)
    model = fc.model.train()
    q0 = q_hist.clone().requires_grad_(True)
    q_phys = physics_condition(fc.physics, q0, u_future[:, 0], fc.dt)
    z_const = model.normalizer.delta_to_z(q_phys - q0[:, -1].detach())
    c = model.condition_encoder(model.history_encoder(q0, u_hist, model.normalizer), q0[:, -1], u_future[:, 0],
                                q_phys + (q0[:, -1] - q0[:, -1].detach()), model.normalizer)
    c_ref = model.condition_encoder.mlp(torch.cat([model.history_encoder(q0, u_hist, model.normalizer),
                                                   model.normalizer.normalize_u(u_future[:, 0]), z_const], -1))
    g, g_ref = (torch.autograd.grad(x.sum(), q0)[0] for x in (c, c_ref))
    assert torch.allclose(c, c_ref) and torch.allclose(g, g_ref, atol=1e-6)


def _repeat_dataset(root: Path) -> Path:
    """Two dev repeats of one command (different measurement noise), one train execution each
    of two commands: the dev validation groups repeats by command."""
    root.mkdir(parents=True)
    default_robot().save_yaml(root / "robot.yaml")
    rng = np.random.default_rng(11)
    for split, n_cmd, n_rep in (("train", 3, 1), ("dev", 1, 2)):
        for c in range(n_cmd):
            t, q, u = synthetic_execution(rng, steps=60)
            for r in range(n_rep):
                noisy = q + rng.normal(0, 5e-4, q.shape)
                write_execution_bag(root / split / f"cmd{c}_r{r}", t, noisy, u)
    return root


def test_validation_is_the_test_protocol_on_dev(tmp_path):
    data = _repeat_dataset(tmp_path / "repeats")
    cfg = tiny_config(train={"val_horizon": 40, "val_starts": 2})
    trainer = quiet_trainer(cfg, data, tmp_path / "flow.pt")
    assert [tuple(g.q.shape[:2]) for g in trainer.dev_groups] == [(2, 60)]
    trainer.model.eval()
    dev = trainer.validate()
    assert set(dev) == {"es_mm", "spread_ratio"}  # 40 steps: no 1-s or 2-s prefix
    assert np.isfinite(dev["es_mm"]) and dev["es_mm"] > 0 and dev["spread_ratio"] > 0
    assert trainer.validate() == dev  # fixed noise: the selection metric is deterministic
    cfg.train.val_horizon = 1000  # longer than the executions: clipped to what the data hold
    assert np.isfinite(quiet_trainer(cfg, data, tmp_path / "f2.pt").validate()["es_mm"])


def test_lambda_geo_is_recalibrated_per_window(synthetic_dataset, tmp_path):
    logs = []
    cfg = tiny_config(train={"stage1_epochs": 1, "val_every": 5})
    trainer = quiet_trainer(cfg, synthetic_dataset, tmp_path / "flow.pt", log=logs.append)
    trainer.run()
    calibrations = [m for m in logs if m.startswith("lambda_geo calibrated")]
    assert [m.split(":")[0] for m in calibrations] == [f"lambda_geo calibrated at H={h}" for h in cfg.train.rollout_windows]
    assert all(np.isfinite(h["dev_es_mm"]) for h in trainer.history)  # the last stage-1 epoch and stage 2
