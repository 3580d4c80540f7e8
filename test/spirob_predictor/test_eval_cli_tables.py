"""spirob-evaluate end to end on synthetic bags (test forecaster injected) and spirob-tables
collecting result folders into the paper's tables."""
import json
from pathlib import Path

import numpy as np
import pytest

from spirob_predictor.evaluation import cli, tables
from test_eval_support import RandomWalkForecaster, write_split


@pytest.fixture(scope="module")
def split(tmp_path_factory):
    return write_split(tmp_path_factory.mktemp("cli") / "synthetic" / "test", repeats=3, steps=120)


def _loader(sigma_scale=1.0, calls=None):
    def load(checkpoint, physics, sampling, data):
        if calls is not None:
            calls.append((checkpoint, physics, sampling))
        return RandomWalkForecaster(sigma_scale=1e-9 if physics else sigma_scale)
    return load


def _evaluate(split, out, *extra, sigma_scale=1.0, calls=None):
    argv = ["--checkpoint", "ckpt.pt", "--data", str(split), "--out", str(out), "--samples", "16",
            "--queries", "4", "--no-progress", *extra]
    return cli.run(argv, loader=_loader(sigma_scale, calls))


def test_evaluate_writes_every_output(split, tmp_path):
    out = tmp_path / "results" / "flow_friction_variation"
    calls = []
    assert _evaluate(split, out, "--steps", "8", "--solver", "midpoint", "--truncate", calls=calls) == 0
    assert calls == [("ckpt.pt", False, {"steps": 8, "solver": "midpoint", "truncate": True})]
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["commands"]) == {"chirp", "curl"}
    assert metrics["horizons"] == {"one_step": 1, "1s": 20, "2s": 40, "5s": 100}
    assert metrics["initial_history"] == "mean"  # the paper's start unless asked otherwise
    keys = {"shape_mm", "ee_mm", "es_mm", "spread_ratio", "m90_pct", "s90_pct"}
    for block in [metrics["mean"], *(c["metrics"] for c in metrics["commands"].values())]:
        assert set(block) == {"one_step", "1s", "2s", "5s"}
        assert set(block["one_step"]) == keys  # no floor for one-step queries
        assert all(set(block[h]) == keys | {"floor_es_mm", "es_to_floor", "floor_s90_pct"} for h in ("1s", "2s", "5s"))
    curl = metrics["commands"]["curl"]
    assert curl["n_repeats"] == 3 and curl["executions"] == ["curl_r00", "curl_r01", "curl_r02"]
    mean_es = np.mean([c["metrics"]["5s"]["es_mm"] for c in metrics["commands"].values()])
    assert metrics["mean"]["5s"]["es_mm"] == pytest.approx(mean_es)
    assert metrics["timing"]["next_step_ms"] > 0 and metrics["timing"]["rollout_5s_s"] > 0
    with np.load(out / "ensembles_curl.npz") as data:
        assert data["predicted"].shape == (16, 100, 23, 2) and data["measured"].shape == (3, 100, 23, 2)
        assert data["t"].shape == (100,) and np.all(np.diff(data["t"]) > 0)
        assert np.abs(data["measured"]).max() < 0.5  # metres, not mm
    for name in ("fig_one_step_curl.png", "fig_one_step_chirp.png", "fig_rollout_curl.png", "fig_rollout_chirp.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = (out / "table.md").read_text()
    assert "| mean | paper | 0.449 | 0.318 |" in table  # paper's Flow, friction variation, Table II
    assert f"{metrics['mean']['5s']['es_mm']:.3f}" in table
    assert (out / "command.txt").read_text().startswith("spirob-evaluate --checkpoint ckpt.pt --data ")


def test_physics_flag_reaches_the_loader(split, tmp_path):
    calls = []
    out = tmp_path / "physics_friction_variation"
    assert _evaluate(split, out, "--physics", "--no-figures", calls=calls) == 0
    assert calls[0][1] is True
    assert json.loads((out / "metrics.json").read_text())["model"] == "physics"


@pytest.mark.parametrize("extra,message", [
    (["--samples", "1"], "--samples >= 2"),
    (["--horizon", "9"], "cannot hold a history"),
])
def test_bad_arguments_exit_2(split, tmp_path, capsys, extra, message):
    argv = ["--checkpoint", "c", "--data", str(split), "--out", str(tmp_path / "o"), "--no-progress", *extra]
    assert cli.run(argv, loader=_loader()) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_missing_data_and_checkpoint_exit_2(tmp_path, capsys):
    assert cli.run(["--checkpoint", "c", "--data", str(tmp_path / "nope"), "--out", str(tmp_path / "o")],
                   loader=_loader()) == 2
    assert "does not exist" in capsys.readouterr().err
    (tmp_path / "d").mkdir()
    assert cli.run(["--checkpoint", str(tmp_path / "none.pt"), "--data", str(tmp_path / "d"),
                    "--out", str(tmp_path / "o")]) == 2
    assert "none.pt" in capsys.readouterr().err


def test_tables_put_ours_next_to_the_papers(split, tmp_path):
    results = tmp_path / "results"
    for variant, scale in (("flow", 1.0), ("cvae", 3.0), ("flow_no_physics", 2.0)):
        assert _evaluate(split, results / f"{variant}_actuation_disturbance", "--no-figures", sigma_scale=scale) == 0
    assert not list(results.glob("*/fig_*.png"))
    (results / "cvae_actuation_disturbance" / "timing.json").write_text(
        json.dumps({"n_params": 2_210_000, "training_min": 17.5, "next_step_ms": 12.25, "rollout_5s_s": 1.5}))
    (results / "unrelated").mkdir()
    out = tables.write_tables(results, results / "README-tables.md")
    text = out.read_text()
    flow = json.loads((results / "flow_actuation_disturbance" / "metrics.json").read_text())["mean"]
    assert f"| Actuation disturbances | Flow | ours | 1 (0) | {flow['one_step']['shape_mm']:.3f} |" in text
    assert "|  |  | paper |  | 0.103 | 0.068 |" in text  # Table II, Flow, actuation
    assert "|  |  | paper |  | 8.785 | 13.438 | 9.290 |  |  | 1.119 | 70.3 | 79.0 |" in text  # Table III
    five = flow["5s"]  # Table III: the floor and the ratio beside the model's ES
    assert (f"| Actuation disturbances | Flow | ours | 1 (0) | {five['shape_mm']:.3f} | {five['ee_mm']:.3f} | "
            f"{five['es_mm']:.3f} | {five['floor_es_mm']:.3f} | {five['es_to_floor']:.2f} |") in text
    assert "| Shape (mm) | ES (mm) | Floor (mm) | ES / floor | D | S90 (%) |" in text  # Table IV
    assert "| Internal friction variation | Flow | ours |  | not run |" in text
    assert "| Actuation disturbances | Without physics | ours |" in text  # Table IV
    assert "|  | CVAE | ours (this machine) | 2.21 | 17.50 | 12.250 | 1.500 |" not in text  # friction only
    assert "|  |  | paper (M4 Max) | ≈ 2.2 | 30.94 | 21.600 | 4.940 |" in text
    assert (results / "fig_fans_side_by_side.png").read_bytes()[:4] == b"\x89PNG"
    summary = json.loads((results / "tables.json").read_text())
    assert set(summary) == {"flow_actuation_disturbance", "cvae_actuation_disturbance",
                            "flow_no_physics_actuation_disturbance"}
    assert summary["cvae_actuation_disturbance"]["timing"]["training_min"] == 17.5
    assert tables.main(["--results", str(results), "--out", str(tmp_path / "t.md"), "--no-figure"]) == 0
    assert tables.main(["--results", str(tmp_path / "missing")]) == 2


def test_training_seeds_of_one_cell_are_averaged_with_their_sd(split, tmp_path):
    """flow_<scenario>/ (seed 0) in one folder and flow_s1_/flow_s2_ in another are one Table III
    cell: their mean +/- sample sd; the split's floor, the same for all, stays one value."""
    own, seeds = tmp_path / "results", tmp_path / "results" / "seeds"
    assert _evaluate(split, own / "flow_friction_variation", "--no-figures", sigma_scale=1.0) == 0
    for seed, scale in ((1, 2.0), (2, 4.0)):
        assert _evaluate(split, seeds / f"flow_s{seed}_friction_variation", "--no-figures", sigma_scale=scale) == 0
    found = tables.collect_results([own, seeds])
    rep = found[("flow", "friction_variation")]
    assert rep.seeds == [0, 1, 2]
    es = [json.loads((f / "metrics.json").read_text())["mean"]["5s"] for f in
          (own / "flow_friction_variation", seeds / "flow_s1_friction_variation", seeds / "flow_s2_friction_variation")]
    values = [m["es_mm"] for m in es]
    assert len(set(values)) == 3  # the sigma scales make the seeds differ
    text = tables.write_tables([own, seeds], own / "README-tables.md", figure=False).read_text()
    cell = f"{np.mean(values):.3f} ± {np.std(values, ddof=1):.3f}"
    assert f"| Internal friction variation | Flow | ours | 3 (0, 1, 2) |" in text and cell in text
    assert f"| {es[0]['floor_es_mm']:.3f} |" in text  # one floor, no "± 0.000"
    assert json.loads((own / "tables.json").read_text())["flow_friction_variation"]["seeds"] == [0, 1, 2]
    # the same seed twice, or a seed scored on another split, is an error naming both folders
    assert _evaluate(split, own / "flow_s1_friction_variation", "--no-figures") == 0
    with pytest.raises(ValueError, match="both training seed 1"):
        tables.collect_results([own, seeds])
    (own / "flow_s1_friction_variation" / "metrics.json").unlink()
    other = write_split(tmp_path / "other" / "test", repeats=3, steps=120, seed=5)
    assert cli.run(["--checkpoint", "c", "--data", str(other), "--out", str(seeds / "flow_s3_friction_variation"),
                    "--samples", "16", "--queries", "4", "--no-progress", "--no-figures"], loader=_loader()) == 0
    with pytest.raises(ValueError, match="different test splits"):
        tables.collect_results([own, seeds])
    assert tables.main(["--results", str(own), str(seeds), "--out", str(tmp_path / "t.md"), "--no-figure"]) == 2


def test_heldout_tables_file_gives_table_vi_one_table_per_test_input(split, tmp_path):
    results = tmp_path / "results"
    curl = []
    for seed, name in ((0, "camera_x"), (1, "camera_x_s1")):  # camera_run.sh's names: seed 0 unsuffixed
        assert _evaluate(split, results / name, "--no-figures", sigma_scale=1.0 + 2 * seed) == 0
        curl.append(json.loads((results / name / "metrics.json").read_text())["commands"]["curl"]["metrics"]["5s"])
    spec = results / "heldout_tables.yaml"
    spec.write_text("tables:\n  - title: Camera\n    rows:\n      - label: X\n"
                    "        folders: {physical: 'camera_x{seed_suffix}'}\n        seeds: [0, 1]\n")
    text, numbers = tables.heldout_tables_markdown(spec)
    assert "Test input 1 (chirp)" in text and "Test input 2 (curl)" in text
    values = [c["es_mm"] for c in curl]
    assert [n["command"] for n in numbers] == ["chirp", "curl"]
    assert numbers[1]["per_seed"]["es_mm"] == pytest.approx(values)
    assert f"{np.mean(values):.2f} ± {np.std(values, ddof=1):.2f}" in text.split("Test input 2")[1]


def test_seeds_scored_from_another_start_are_refused_and_an_unwritten_key_reads_as_its_old_default(split, tmp_path):
    results = tmp_path / "results"
    for name in ("flow_friction_variation", "flow_s1_friction_variation"):
        assert _evaluate(split, results / name, "--no-figures") == 0
    old = results / "flow_friction_variation" / "metrics.json"  # an older spirob-evaluate wrote no initial_history
    metrics = json.loads(old.read_text())
    assert metrics.pop("initial_history") == "mean"
    old.write_text(json.dumps(metrics))
    assert tables.collect_results(results)[("flow", "friction_variation")].seeds == [0, 1]
    old.write_text(json.dumps(dict(metrics, initial_history="own")))
    with pytest.raises(ValueError, match="differ in initial_history: 'own' against 'mean'"):
        tables.collect_results(results)


def test_split_training_seed_only_strips_a_seed_suffix():
    assert tables.split_training_seed("flow_s12_actuation_disturbance") == ("flow_actuation_disturbance", 12)
    assert tables.split_training_seed("flow_short_history_s2_friction_variation") == (
        "flow_short_history_friction_variation", 2)
    assert tables.split_training_seed("camera_cvae_s1") == ("camera_cvae", 1)
    assert tables.split_training_seed("flow_friction_variation") == ("flow_friction_variation", 0)
    assert tables.split_training_seed("mystery_s1_friction_variation") == ("mystery_s1_friction_variation", 0)


def test_heldout_tables_file_averages_evaluation_then_training_seeds(split, tmp_path):
    results = tmp_path / "results"
    figures = {}
    for seed, scale in ((0, 1.0), (1, 3.0)):
        for ev in (0, 1):
            out = results / "held" / f"flow_s{seed}_friction_variation_eval{ev}"
            assert _evaluate(split, out, "--no-figures", "--seed", str(ev), sigma_scale=scale) == 0
            figures[seed, ev] = json.loads((out / "metrics.json").read_text())["mean"]["5s"]["es_mm"]
    spec = results / "heldout_tables.yaml"
    spec.write_text("tables:\n  - title: Trial\n    note: two seeds\n    rows:\n"
                    "      - label: Flow trial\n        folders: {friction_variation: 'held/flow_s{seed}_{scenario}_eval*'}\n"
                    "        seeds: [0, 1]\n        eval_seeds: [0, 1]\n")
    text, numbers = tables.heldout_tables_markdown(spec)
    per_seed = [np.mean([figures[s, 0], figures[s, 1]]) for s in (0, 1)]
    assert numbers[0]["per_seed"]["es_mm"] == pytest.approx(per_seed)
    row = next(line for line in text.splitlines() if line.startswith("| Flow trial |"))
    assert row.startswith("| Flow trial | 2 (0, 1) | 0, 1 | 40 | ")
    assert f"| {np.mean(per_seed):.2f} ± {np.std(per_seed, ddof=1):.2f} |" in row
    assert "Internal friction variation (test split generator seed unrecorded, the split's own S90" in text
    assert "Actuation disturbances" not in text  # the row names friction only
    assert tables.main(["--results", str(results), "--heldout-tables", str(spec), "--out",
                        str(tmp_path / "t.md"), "--no-figure"]) == 0
    assert "### Trial" in (tmp_path / "t.md").read_text()
    both = spec.read_text()
    spec.write_text(both.replace("{friction_variation: 'held/flow_s{seed}_{scenario}_eval*'}",
                                 "held/flow_s{seed}_{scenario}_eval*"))  # one glob: every scenario
    with pytest.raises(ValueError, match="on actuation_disturbance.* holds evaluation seeds \\[\\]"):
        tables.heldout_tables_markdown(spec)
    spec.write_text(both.replace("eval_seeds: [0, 1]", "eval_seeds: [0, 1, 2]"))
    with pytest.raises(ValueError, match=r"holds evaluation seeds \[0, 1\].*the table says \[0, 1, 2\]"):
        tables.heldout_tables_markdown(spec)
    spec.write_text("tables:\n  - title: T\n    rows:\n      - label: x\n        folder: typo\n")
    with pytest.raises(ValueError, match="needs label and folders"):
        tables.load_heldout_tables(spec)
    assert tables.main(["--results", str(results), "--heldout-tables", str(tmp_path / "missing.yaml")]) == 2


def test_result_names_parse_into_variant_and_scenario():
    assert tables.parse_result_name("flow_short_history_friction_variation") == ("flow_short_history",
                                                                                "friction_variation")
    assert tables.parse_result_name("physics_actuation_disturbance") == ("physics", "actuation_disturbance")
    assert tables.parse_result_name("flow_physical") == ("flow", "physical")
    assert tables.parse_result_name("camera_cvae") == ("cvae", "physical")
    assert tables.parse_result_name("camera_small_physics") is None  # not a table entry
    assert tables.parse_result_name("mystery_friction_variation") is None


def test_real_tiny_checkpoint_end_to_end(tmp_path):
    """spirob-train (tiny Flow, debug) -> spirob-evaluate (model and --physics) -> spirob-tables."""
    from spirob_predictor.training import cli as train_cli

    data = tmp_path / "synthetic"
    for seed, split in enumerate(("train", "dev", "test")):
        write_split(data / split, repeats=2, steps=100, seed=seed)
    ckpt = tmp_path / "flow_tiny.pt"
    config = Path(__file__).resolve().parents[2] / "config" / "train" / "flow_tiny.yaml"
    assert train_cli.main(["--config", str(config), "--data", str(data), "--out", str(ckpt), "--debug",
                           "--no-progress"]) == 0
    results = tmp_path / "results"
    common = ["--data", str(data / "test"), "--samples", "4", "--queries", "2", "--horizon", "2", "--no-progress",
              "--no-figures"]
    assert cli.run(["--checkpoint", str(ckpt), "--out", str(results / "flow_friction_variation"),
                    "--steps", "2", *common]) == 0
    assert cli.run(["--checkpoint", str(ckpt), "--physics", "--out", str(results / "physics_friction_variation"),
                    *common]) == 0
    flow = json.loads((results / "flow_friction_variation" / "metrics.json").read_text())
    physics = json.loads((results / "physics_friction_variation" / "metrics.json").read_text())
    assert flow["model"] == "flow" and flow["steps"] == 2 and flow["timing"]["n_params"] > 0
    assert flow["timing"]["training_min"] >= 0
    assert physics["model"] == "physics" and physics["mean"]["2s"]["spread_ratio"] == 0.0  # deterministic
    text = tables.write_tables(results, results / "README-tables.md", figure=False).read_text()
    assert f"| Internal friction variation | Flow | ours | 1 (0) | {flow['mean']['one_step']['shape_mm']:.3f} |" in text
    # A 2-s evaluation fills no 5-s table cell: they say n/a rather than another horizon's value.
    assert "| Internal friction variation | Physics reference (deterministic) | ours | 1 (0) | n/a | n/a |" in text


def test_evaluate_from_each_repeats_own_history_records_it(split, tmp_path):
    mean, own = tmp_path / "mean", tmp_path / "own"
    assert _evaluate(split, mean, "--no-figures") == 0
    assert _evaluate(split, own, "--no-figures", "--initial-history", "own") == 0
    a, b = (json.loads((f / "metrics.json").read_text()) for f in (mean, own))
    assert b["initial_history"] == "own" and "own" in (own / "command.txt").read_text()
    assert a["mean"]["5s"]["floor_es_mm"] == b["mean"]["5s"]["floor_es_mm"]  # the same split, the same floor
    with np.load(own / "ensembles_curl.npz") as data:  # sample k starts where repeat k mod 3 was
        first = data["predicted"][:, 0]
        assert np.abs(first[0::3] - first[0]).max() < np.abs(first[1] - first[0]).max()
    with pytest.raises(SystemExit) as exc:  # argparse refuses it, with its choices
        _evaluate(split, tmp_path / "x", "--initial-history", "median")
    assert exc.value.code == 2
