"""Seed ensembles: spirob-ensemble bundles checkpoints of one config into one checkpoint that
load_forecaster samples as an equal-weight mixture (K split over the members, in order)."""
from __future__ import annotations

import contextlib
import json
from pathlib import Path

import pytest
import torch

from spirob_predictor.checkpoint import (CheckpointError, load_forecaster, read_checkpoint, save_ensemble,
                                         write_checkpoint)
from spirob_predictor.evaluation.cli import run as evaluate_main
from spirob_predictor.forecaster import EnsembleForecaster
from spirob_predictor.models.compiled_flow import bf16_supported, run_jobs
from spirob_predictor.runtime.online import OnlineConfig, OnlinePredictor
from spirob_predictor.training.cli import main as train_main
from spirob_predictor.training.ensemble import main as ensemble_main
from training_support import TINY


@pytest.fixture(scope="module")
def members(synthetic_dataset, tmp_path_factory) -> list[Path]:
    out = tmp_path_factory.mktemp("members")
    paths = [out / f"tiny_s{seed}.pt" for seed in (0, 1, 2)]
    for seed, path in zip((0, 1, 2), paths):
        assert train_main(["--config", str(TINY), "--data", str(synthetic_dataset), "--out", str(path), "--debug",
                           "--seed", str(seed), "--no-progress"]) == 0
    return paths


def _history(fc, horizon: int = 7):
    gen = torch.Generator().manual_seed(5)
    q = 0.05 * torch.randn(fc.history_length, 23, generator=gen)
    return q, torch.full((fc.history_length, 2), 3.0), torch.full((horizon, 2), 4.0)


def test_the_ensemble_is_its_members_mixed_in_order(members, tmp_path):
    path = save_ensemble(tmp_path / "ens.pt", members)
    fc = load_forecaster(path)
    assert isinstance(fc, EnsembleForecaster) and len(fc.members) == 3 and fc.split(8) == [3, 3, 2]
    data = read_checkpoint(path)
    assert data["config"]["sampling"] == read_checkpoint(members[0])["config"]["sampling"]
    assert [m["seed"] for m in data["train"]["members"]] == [0, 1, 2]
    q, u, uf = _history(fc)
    out = fc.rollout(q, u, uf, 8, torch.Generator().manual_seed(3))
    assert out.shape == (8, 7, 23) and torch.isfinite(out).all()
    gen = torch.Generator().manual_seed(3)  # the same draws, member by member
    alone = [load_forecaster(m).rollout(q, u, uf, k, gen) for m, k in zip(members, (3, 3, 2))]
    torch.testing.assert_close(out, torch.cat(alone), rtol=0, atol=1e-6)
    assert (alone[0].mean(0) - alone[1].mean(0)).abs().max() > 0  # the members are different models
    one = fc.one_step(q[None], u[None], uf[:1], 5, torch.Generator().manual_seed(0))
    assert one.shape == (5, 1, 23)
    fc.steps = 3  # the sampling settings reach every member
    assert all(m.steps == 3 for m in fc.members) and fc.steps == 3


def test_rollout_each_gives_each_member_its_block_of_rows(members, tmp_path):
    """One sample per history: member i draws the rows it draws as samples in rollout, so from
    copies of one history rollout_each is rollout draw for draw, and a history moved inside a
    member's block changes that row alone."""
    fc = load_forecaster(save_ensemble(tmp_path / "ens.pt", members, weights=[1, 2, 1]))
    q, u, uf = _history(fc)
    k = 8
    assert fc.split(k) == [2, 4, 2]
    copies, u_hist = q.expand(k, -1, -1), u.expand(k, -1, -1)
    for compiled in (True, False):
        fc.compiled = compiled
        one = fc.rollout(q, u, uf, k, torch.Generator().manual_seed(3))
        each = fc.rollout_each(copies, u_hist, uf, torch.Generator().manual_seed(3))
        torch.testing.assert_close(each, one, rtol=0, atol=1e-6)
        moved = copies.clone()
        moved[5] = moved[5] + 0.05  # a row of member 1's block (rows 2-5)
        other = fc.rollout_each(moved, u_hist, uf, torch.Generator().manual_seed(3))
        assert ((other - each).abs().amax((1, 2)) > 1e-4).tolist() == [False] * 5 + [True, False, False]


def test_the_bundle_can_set_bf16_sampling_for_every_member(members, synthetic_dataset, tmp_path, capsys):
    path = tmp_path / "ens_bf16.pt"
    assert ensemble_main(["--out", str(path), "--bf16", *map(str, members)]) == 0
    assert "bf16 sampling" in capsys.readouterr().out
    data, plain = read_checkpoint(path), read_checkpoint(save_ensemble(tmp_path / "ens.pt", members))
    assert data["config"]["sampling"] == {**plain["config"]["sampling"], "bf16": True}
    assert all(m["config"]["sampling"]["bf16"] for m in data["members"]) and data["train"]["sampling"] == {"bf16": True}
    for mine, theirs in zip(data["members"], plain["members"]):  # the weights are the members' own
        assert all(torch.equal(mine["state_dict"][k], v) for k, v in theirs["state_dict"].items())
    fc = load_forecaster(path)
    assert fc.bf16 and all(m.bf16 for m in fc.members) and not load_forecaster(members[0]).bf16
    with pytest.raises(CheckpointError, match="sampling"):
        save_ensemble(tmp_path / "bad.pt", members, {"precision": "bf16"})
    assert not (tmp_path / "bad.pt").exists()
    # spirob-evaluate samples at the checkpoint's precision unless told, and records what ran.
    for flag, precision in (([], "bf16" if bf16_supported() else "fp32"), (["--no-bf16"], "fp32")):
        out = tmp_path / f"eval{len(flag)}"
        assert evaluate_main(["--checkpoint", str(path), "--data", str(synthetic_dataset / "test"), "--out", str(out),
                              "--samples", "4", "--queries", "1", "--horizon", "0.2", "--no-figures", "--no-progress",
                              *flag]) == 0
        assert json.loads((out / "metrics.json").read_text())["precision"] == precision


def test_the_online_core_samples_an_ensemble(members, tmp_path):
    fc = load_forecaster(save_ensemble(tmp_path / "ens.pt", members[:2]))
    core = OnlinePredictor(fc, OnlineConfig(horizon_s=0.1, n_samples=5))
    assert core.sampling == {"steps": fc.steps, "solver": fc.solver}


def test_evaluate_scores_an_ensemble(members, synthetic_dataset, tmp_path):
    path = save_ensemble(tmp_path / "ens.pt", members)
    rc = evaluate_main(["--checkpoint", str(path), "--data", str(synthetic_dataset / "test"), "--out",
                        str(tmp_path / "eval"), "--samples", "4", "--queries", "2", "--horizon", "0.5",
                        "--no-figures", "--no-progress"])
    metrics = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    assert rc == 0 and metrics["model"] == "ensemble"
    assert metrics["timing"]["n_params"] == sum(sum(p.numel() for p in load_forecaster(m).model.parameters())
                                                for m in members)


def test_members_that_do_not_form_an_ensemble_are_refused(members, synthetic_dataset, tmp_path, capsys):
    with pytest.raises(CheckpointError, match="at least 2"):
        save_ensemble(tmp_path / "one.pt", members[:1])
    other = tmp_path / "wide.pt"
    assert train_main(["--config", str(TINY), "--data", str(synthetic_dataset), "--out", str(other), "--debug",
                       "--no-progress"]) == 0
    data = torch.load(other, weights_only=True)
    data["config"]["model"]["head_hidden"] = 48
    torch.save(data, other)
    with pytest.raises(CheckpointError, match="another config"):
        save_ensemble(tmp_path / "bad.pt", [members[0], other])
    # The robot description to the last bits (another host's libm) is one dataset; a changed link is not.
    for scale, accepted in ((1 + 1e-15, True), (1 + 1e-3, False)):
        data = torch.load(members[1], weights_only=True)
        data["robot"]["link_inertias_kgm2"] = [v * scale for v in data["robot"]["link_inertias_kgm2"]]
        torch.save(data, tmp_path / "robot.pt")
        if accepted:
            save_ensemble(tmp_path / "ok.pt", [members[0], tmp_path / "robot.pt"])
        else:
            with pytest.raises(CheckpointError, match="another robot"):
                save_ensemble(tmp_path / "bad.pt", [members[0], tmp_path / "robot.pt"])
    # A member saved before a config key existed (its default then implied) joins one saved after;
    # the same key at another value is another config, and a broken config is refused by name.
    for key, value, accepted in (("rollout_burn_in_source_correlation", None, True),
                                 ("rollout_burn_in_source_correlation", 0.5, False),
                                 ("rollout_samples", 1, False)):
        data = torch.load(members[1], weights_only=True)
        data["config"]["train"].pop(key) if accepted else data["config"]["train"].__setitem__(key, value)
        torch.save(data, tmp_path / "older.pt")
        if accepted:
            save_ensemble(tmp_path / "ok.pt", [members[0], tmp_path / "older.pt"])
        else:
            with pytest.raises(CheckpointError, match="another config" if value == 0.5 else "rollout_samples"):
                save_ensemble(tmp_path / "bad.pt", [members[0], tmp_path / "older.pt"])
    nested = save_ensemble(tmp_path / "ens.pt", members[:2])
    with pytest.raises(CheckpointError, match="cannot"):
        save_ensemble(tmp_path / "bad.pt", [nested, members[2]])
    assert ensemble_main(["--out", str(tmp_path / "bad.pt"), str(members[0]), str(tmp_path / "missing.pt")]) == 2
    assert "not found" in capsys.readouterr().err and not (tmp_path / "bad.pt").exists()
    # a damaged ensemble file is refused by name
    data = torch.load(nested, weights_only=True)
    data["members"] = data["members"][:1]
    torch.save(data, tmp_path / "damaged.pt")
    with pytest.raises(CheckpointError, match="at least 2 members"):
        load_forecaster(tmp_path / "damaged.pt")


def test_across_configs_mixes_recipes_but_not_their_sampling(members, synthetic_dataset, tmp_path, capsys):
    """--across-configs: members of another training config (here a wider head: other weights'
    shapes) join, each sampled through its own model; the sampling config must still agree, and
    a re-bundle of the mixture keeps the permission."""
    config = tmp_path / "flow_tiny_wide.yaml"
    config.write_text(f"base: {TINY}\nname: flow_tiny_wide\nmodel:\n  head_hidden: 48\n")
    wide = tmp_path / "wide.pt"
    assert train_main(["--config", str(config), "--data", str(synthetic_dataset), "--out", str(wide), "--debug",
                       "--no-progress", "--seed", "3"]) == 0
    mixture = tmp_path / "mixture.pt"
    assert ensemble_main(["--out", str(mixture), str(members[0]), str(wide)]) == 2
    assert "--across-configs" in capsys.readouterr().err and not mixture.exists()
    assert ensemble_main(["--out", str(mixture), "--across-configs", "--weights", "1,3", str(members[0]),
                          str(wide)]) == 0
    assert "across configs" in capsys.readouterr().out
    data = read_checkpoint(mixture)
    assert data["train"]["across_configs"] is True
    assert [m["config"] for m in data["train"]["members"]] == ["flow_tiny", "flow_tiny_wide"]
    fc = load_forecaster(mixture)
    assert fc.split(8) == [2, 6] and fc.members[1].model.head.z_in.out_features == 48
    q, u, uf = _history(fc)
    gen = torch.Generator().manual_seed(3)  # the same draws, member by member
    alone = [load_forecaster(m).rollout(q, u, uf, k, gen) for m, k in zip((members[0], wide), (2, 6))]
    torch.testing.assert_close(fc.rollout(q, u, uf, 8, torch.Generator().manual_seed(3)), torch.cat(alone),
                               rtol=0, atol=1e-6)
    # A re-bundle (bf16 sampling for all) keeps the mixture a mixture.
    assert ensemble_main(["--out", str(tmp_path / "mixture_bf16.pt"), "--bf16", str(mixture)]) == 0
    assert read_checkpoint(tmp_path / "mixture_bf16.pt")["train"]["across_configs"] is True
    # Another sampling config is refused even across configs: the ensemble samples its members alike.
    other = torch.load(wide, weights_only=True)
    other["config"]["sampling"]["steps"] = 7
    torch.save(other, tmp_path / "steps7.pt")
    with pytest.raises(CheckpointError, match="another sampling config"):
        save_ensemble(tmp_path / "bad.pt", [members[0], tmp_path / "steps7.pt"], across_configs=True)


@pytest.mark.parametrize("threads", [2, 3, 5])
def test_thread_shares_across_members_give_the_same_ensemble(members, tmp_path, threads):
    fc = load_forecaster(save_ensemble(tmp_path / "ens.pt", members))
    assert all(m.runs_compiled for m in fc.members)
    q, u, uf = _history(fc)

    def sample(n_threads: int) -> torch.Tensor:
        gen = torch.Generator().manual_seed(11)
        jobs = [m.job(q[None], u[None], uf[None], k, gen) for m, k in zip(fc.members, fc.split(10))]
        run_jobs(jobs, n_threads)  # shares cut across the members' sample blocks
        return torch.cat([job.result()[:, 0] for job in jobs])

    one = sample(1)
    torch.testing.assert_close(one, sample(threads), rtol=0, atol=1e-6)  # row tiles of 4 or 1: rounding only
    torch.testing.assert_close(one, fc.rollout(q, u, uf, 10, torch.Generator().manual_seed(11)), rtol=0, atol=0)


def test_next_step_and_members_off_the_compiled_path_keep_the_draws(members, tmp_path):
    fc = load_forecaster(save_ensemble(tmp_path / "ens.pt", members))
    q, u, uf = _history(fc)
    first = fc.rollout(q, u, uf[:1], 10, torch.Generator().manual_seed(3))
    step = fc.one_step(q[None], u[None], uf[None, 0], 10, torch.Generator().manual_seed(3))
    assert step.shape == (10, 1, fc.robot.n_joints) and torch.equal(step[:, 0], first[:, 0])
    compiled = fc.rollout(q, u, uf, 10, torch.Generator().manual_seed(11))
    fc.members[1].compiled = False  # member 1 on the torch path: the draws stay in member order
    mixed = fc.rollout(q, u, uf, 10, torch.Generator().manual_seed(11))
    shares = fc.split(10)
    torch.testing.assert_close(mixed, compiled, rtol=0, atol=2e-5)  # compiled vs torch: rounding only
    assert not torch.equal(mixed[shares[0]:shares[0] + shares[1]], compiled[shares[0]:shares[0] + shares[1]])
    assert torch.equal(mixed[:shares[0]], compiled[:shares[0]])


def test_the_bundle_can_sample_a_source_correlated_in_time(members, synthetic_dataset, tmp_path, capsys):
    path = tmp_path / "ens_rho.pt"
    assert ensemble_main(["--out", str(path), "--source-correlation", "0.6", *map(str, members)]) == 0
    assert "source correlation 0.6" in capsys.readouterr().out
    data = read_checkpoint(path)
    assert all(m["config"]["sampling"]["source_correlation"] == 0.6 for m in [data, *data["members"]])
    fc, plain = load_forecaster(path), load_forecaster(save_ensemble(tmp_path / "ens.pt", members))
    assert fc.source_correlation == 0.6 and plain.source_correlation == 0.0
    q, u, uf = _history(fc, horizon=20)
    correlated = fc.rollout(q, u, uf, 9, torch.Generator().manual_seed(3))
    independent = plain.rollout(q, u, uf, 9, torch.Generator().manual_seed(3))
    assert torch.equal(correlated[:, 0], independent[:, 0])  # the first transition's draw is the same
    assert (correlated - independent).abs().max() > 1e-4
    fc.source_correlation = 0.0  # settable, reaching every member: then the plain bundle's draws
    torch.testing.assert_close(fc.rollout(q, u, uf, 9, torch.Generator().manual_seed(3)), independent, rtol=0, atol=0)
    for bad in ("1.0", "nan"):
        assert ensemble_main(["--out", str(tmp_path / "bad.pt"), "--source-correlation", bad, *map(str, members)]) == 2
        assert "source_correlation" in capsys.readouterr().err and not (tmp_path / "bad.pt").exists()
    with pytest.raises(ValueError, match="untruncated"):
        fc.truncate, fc.source_correlation = True, 0.5
    fc.truncate = False  # the node's live check: refuses as the setter does, and sets nothing
    fc.validate_source_correlation(0.5)
    assert fc.source_correlation == 0.0 and all(m.source_correlation == 0.0 for m in fc.members)
    with pytest.raises(ValueError, match=r"\(-1, 1\)"):
        fc.validate_source_correlation(1.0)
    # A bundle re-bundled with other sampling: the same members and record, the new default.
    bf16 = save_ensemble(tmp_path / "ens_bf16.pt", members, {"bf16": True})
    assert ensemble_main(["--out", str(tmp_path / "again.pt"), "--source-correlation", "0.6", str(bf16)]) == 0
    assert "3 members" in capsys.readouterr().out
    again = read_checkpoint(tmp_path / "again.pt")
    assert again["train"]["members"] == read_checkpoint(bf16)["train"]["members"]
    assert again["train"]["sampling"] == {"bf16": True, "source_correlation": 0.6}
    assert again["train"]["rebundled_from"]["checkpoint"] == str(bf16)
    for mine, theirs in zip(again["members"], data["members"]):
        assert mine["config"]["sampling"] == {**theirs["config"]["sampling"], "bf16": True}
        assert all(torch.equal(mine["state_dict"][k], v) for k, v in theirs["state_dict"].items())
    # spirob-evaluate samples at the checkpoint's correlation unless told, and records it.
    common = ["--data", str(synthetic_dataset / "test"), "--samples", "4", "--queries", "1", "--horizon", "0.3",
              "--no-figures", "--no-progress"]
    for flag, rho in (([], 0.6), (["--source-correlation", "0"], 0.0), (["--source-correlation", "-0.3"], -0.3)):
        out = tmp_path / f"eval{rho}"
        assert evaluate_main(["--checkpoint", str(path), "--out", str(out), *common, *flag]) == 0
        assert json.loads((out / "metrics.json").read_text())["source_correlation"] == rho
    assert evaluate_main(["--checkpoint", str(path), "--out", str(tmp_path / "t"), *common, "--truncate"]) == 2
    assert "--source-correlation 0" in capsys.readouterr().err


def test_the_bundle_and_spirob_evaluate_take_a_source_scale(members, synthetic_dataset, tmp_path, capsys):
    path = tmp_path / "ens_scale.pt"
    assert ensemble_main(["--out", str(path), "--source-scale", "1.2", *map(str, members)]) == 0
    assert "source scale 1.2" in capsys.readouterr().out
    fc, plain = load_forecaster(path), load_forecaster(save_ensemble(tmp_path / "ens.pt", members))
    assert fc.source_scale == 1.2 and all(m.source_scale == 1.2 for m in fc.members) and plain.source_scale == 1.0
    q, u, uf = _history(fc, horizon=20)
    scaled = fc.rollout(q, u, uf, 9, torch.Generator().manual_seed(3))
    assert (scaled - plain.rollout(q, u, uf, 9, torch.Generator().manual_seed(3))).abs().max() > 1e-4
    fc.source_scale = 1.0  # settable, reaching every member: then the plain bundle's draws
    assert torch.equal(fc.rollout(q, u, uf, 9, torch.Generator().manual_seed(3)),
                       plain.rollout(q, u, uf, 9, torch.Generator().manual_seed(3)))
    for bad in ("0", "-1", "nan", "inf"):
        assert ensemble_main(["--out", str(tmp_path / "bad.pt"), "--source-scale", bad, *map(str, members)]) == 2
        assert "source_scale" in capsys.readouterr().err and not (tmp_path / "bad.pt").exists()
    common = ["--data", str(synthetic_dataset / "test"), "--samples", "4", "--queries", "1", "--horizon", "0.3",
              "--no-figures", "--no-progress"]
    for flag, scale in (([], 1.2), (["--source-scale", "0.8"], 0.8)):  # the checkpoint's unless told, recorded
        out = tmp_path / f"eval{scale}"
        assert evaluate_main(["--checkpoint", str(path), "--out", str(out), *common, *flag]) == 0
        assert json.loads((out / "metrics.json").read_text())["source_scale"] == scale
    assert evaluate_main(["--checkpoint", str(path), "--out", str(tmp_path / "z"), *common, "--source-scale", "0"]) == 2
    assert "source_scale" in capsys.readouterr().err


def test_member_weights_set_the_members_shares_of_the_samples(members, tmp_path, capsys):
    equal = load_forecaster(save_ensemble(tmp_path / "ens.pt", members))
    assert [equal.split(k) for k in (8, 64, 3)] == [[3, 3, 2], [22, 21, 21], [1, 1, 1]]  # as before weights
    path = tmp_path / "weighted.pt"
    assert ensemble_main(["--out", str(path), "--weights", "2,2,1", *map(str, members)]) == 0
    assert "weights 2 2 1" in capsys.readouterr().out
    fc = load_forecaster(path)
    assert read_checkpoint(path)["member_weights"] == [2.0, 2.0, 1.0] and fc.weights == (2.0, 2.0, 1.0)
    assert fc.split(64) == [26, 25, 13] and fc.split(5) == [2, 2, 1] and sum(fc.split(7)) == 7
    q, u, uf = _history(fc)
    out = fc.rollout(q, u, uf, 10, torch.Generator().manual_seed(3))
    gen = torch.Generator().manual_seed(3)  # member by member, in their shares
    alone = [load_forecaster(m).rollout(q, u, uf, k, gen) for m, k in zip(members, fc.split(10))]
    torch.testing.assert_close(out, torch.cat(alone), rtol=0, atol=1e-6)
    # Re-bundled with other sampling, the weights stay unless new ones are given.
    assert ensemble_main(["--out", str(tmp_path / "again.pt"), "--source-correlation", "0.3", str(path)]) == 0
    assert load_forecaster(tmp_path / "again.pt").weights == (2.0, 2.0, 1.0)
    for bad in ("2,1", "1,0,1", "1,nan,1", "a,b,c"):
        with pytest.raises(SystemExit) if bad == "a,b,c" else contextlib.nullcontext():  # argparse: exit 2
            assert ensemble_main(["--out", str(tmp_path / "bad.pt"), "--weights", bad, *map(str, members)]) == 2
        assert not (tmp_path / "bad.pt").exists()
    data = torch.load(path, weights_only=True)
    data["member_weights"] = [1.0, -1.0, 1.0]
    torch.save(data, tmp_path / "damaged.pt")
    with pytest.raises(CheckpointError, match="member weights"):
        load_forecaster(tmp_path / "damaged.pt")


def test_one_member_of_a_bundle_can_be_written_as_a_checkpoint_of_its_own(members, tmp_path, capsys):
    bundle = tmp_path / "ens.pt"
    assert ensemble_main(["--out", str(bundle), "--weights", "2,2,1", *map(str, members)]) == 0
    one = tmp_path / "m1.pt"
    assert ensemble_main(["--member", "1", "--out", str(one), str(bundle)]) == 0
    assert f"member 1 of {bundle}" in capsys.readouterr().out
    data = read_checkpoint(one)
    assert data["model_type"] == "flow" and data["config"]["train"]["seed"] == 1
    assert data["train"]["extracted_from"]["member"] == 1 and data["train"]["extracted_from"]["checkpoint"] == str(bundle)
    q, u, uf = _history(load_forecaster(one))  # it samples as the member file it came from
    torch.testing.assert_close(load_forecaster(one).rollout(q, u, uf, 4, torch.Generator().manual_seed(2)),
                               load_forecaster(members[1]).rollout(q, u, uf, 4, torch.Generator().manual_seed(2)),
                               rtol=0, atol=0)
    # A member written out of a bf16 bundle joins the other members again (bf16 is inference only) ...
    assert ensemble_main(["--out", str(tmp_path / "bf16.pt"), "--bf16", *map(str, members)]) == 0
    assert ensemble_main(["--member", "0", "--out", str(tmp_path / "m0_bf16.pt"), str(tmp_path / "bf16.pt")]) == 0
    assert read_checkpoint(tmp_path / "m0_bf16.pt")["config"]["sampling"]["bf16"]
    assert ensemble_main(["--out", str(tmp_path / "again.pt"), str(tmp_path / "m0_bf16.pt"), *map(str, members[1:])]) == 0
    assert read_checkpoint(tmp_path / "again.pt")["config"]["sampling"]["bf16"] is True  # the first member's
    # ... but not one whose training sampled otherwise (the solver of the training rollouts).
    data = read_checkpoint(members[2])
    data["config"] = {**data["config"], "sampling": {**data["config"]["sampling"], "solver": "midpoint"}}
    torch.save(data, tmp_path / "midpoint.pt")
    assert ensemble_main(["--out", str(tmp_path / "bad.pt"), str(members[0]), str(tmp_path / "midpoint.pt")]) == 2
    assert "another config" in capsys.readouterr().err
    for argv, message in ((["--member", "3", str(bundle)], "no member 3; it has 3"),
                          (["--member", "0", str(members[0])], "not an ensemble"),
                          (["--member", "0", "--bf16", str(bundle)], "no other option"),
                          (["--member", "0", str(bundle), str(bundle)], "one ensemble file")):
        assert ensemble_main(["--out", str(tmp_path / "bad.pt"), *argv]) == 2
        assert message in capsys.readouterr().err
        assert not (tmp_path / "bad.pt").exists()


def test_an_edited_checkpoint_written_back_loads_with_the_edit(members, tmp_path):
    """write_checkpoint is how tools outside the package (scale_latent.py) save an edited payload."""
    data = read_checkpoint(members[0])
    key = next(k for k, v in data["state_dict"].items() if v.is_floating_point())
    data["state_dict"][key] = 2.0 * data["state_dict"][key]
    data["train"] = {**data["train"], "edited": True}
    path = write_checkpoint(data, tmp_path / "sub" / "edited.pt")
    assert path.is_file() and not list(path.parent.glob("*.tmp"))  # the rename happened, nothing half-written
    again = read_checkpoint(path)
    assert again["train"]["edited"] is True
    torch.testing.assert_close(again["state_dict"][key], 2.0 * read_checkpoint(members[0])["state_dict"][key])
    assert load_forecaster(path) is not None


def test_the_bundle_can_project_onto_its_training_splits_joint_range(members, synthetic_dataset, tmp_path, capsys):
    """--data-limits: every member's projection covers the dataset's training configurations (the
    synthetic bags sit a little past the nominal limits: their measurement noise); a missing dataset
    is refused without writing; a limited bundle is not limited again."""
    from spirob_predictor.data.dataset import load_dataset
    from spirob_predictor.models.transition import limits_covering

    path = tmp_path / "limited.pt"
    assert ensemble_main(["--out", str(path), "--data-limits", str(synthetic_dataset), *map(str, members)]) == 0
    assert f"projection limits of {synthetic_dataset}" in capsys.readouterr().out
    q = torch.cat([torch.as_tensor(e.q, dtype=torch.float32)
                   for e in load_dataset(synthetic_dataset, ("train",)).splits["train"]])
    fc, plain = load_forecaster(path), load_forecaster(save_ensemble(tmp_path / "plain.pt", members))
    lower, upper = limits_covering(plain.members[0].model.lower, plain.members[0].model.upper, q)
    assert (upper > plain.members[0].model.upper).any()  # the test data reaches past a limit
    assert all(torch.equal(m.model.upper, upper) and torch.equal(m.model.lower, lower) for m in fc.members)
    assert read_checkpoint(path)["train"]["projection_limits_from"] == str(synthetic_dataset)
    rescaled = tmp_path / "rescaled.pt"  # a re-bundle with other sampling keeps the limits and their record
    assert ensemble_main(["--out", str(rescaled), "--source-scale", "0.8", str(path)]) == 0
    again = read_checkpoint(rescaled)["train"]
    assert again["projection_limits_from"] == str(synthetic_dataset)
    assert again["rebundled_from"]["checkpoint"] == str(path) and "rebundled_from" not in again["rebundled_from"]
    assert all(torch.equal(m.model.upper, upper) for m in load_forecaster(rescaled).members)
    twice = tmp_path / "twice.pt"
    assert ensemble_main(["--out", str(twice), "--bf16", str(rescaled)]) == 0
    assert read_checkpoint(twice)["train"]["rebundled_from"]["rebundled_from"]["checkpoint"] == str(path)
    assert ensemble_main(["--out", str(tmp_path / "again.pt"), "--data-limits", str(synthetic_dataset), str(path)]) == 2
    assert "already" in capsys.readouterr().err and not (tmp_path / "again.pt").exists()
    assert ensemble_main(["--out", str(tmp_path / "bad.pt"), "--data-limits", str(tmp_path / "nowhere"),
                          *map(str, members)]) == 2
    assert "nowhere" in capsys.readouterr().err and not (tmp_path / "bad.pt").exists()
    assert ensemble_main(["--member", "0", "--data-limits", str(synthetic_dataset), "--out", str(tmp_path / "m.pt"),
                          str(path)]) == 2
