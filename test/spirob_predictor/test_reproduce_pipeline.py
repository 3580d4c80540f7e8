"""python -m spirob_predictor.apps.reproduce: configs and budgets, argument errors, and the whole
pipeline (tiny Flow, CVAE and diffusion trained for a few steps on a small generated bag
dataset, evaluated, timed, tables regenerated; a second run skips what is done)."""
import json
import shutil
from pathlib import Path

import pytest
import yaml

from spirob_predictor.apps import reproduce
from spirob_predictor.evaluation.tables import TIMING_KEYS
from test_eval_support import write_split

CONFIG_DIR = Path(__file__).resolve().parents[2] / "config" / "train"
HEADS = ("flow", "cvae", "diffusion")


def _settings(tmp_path, **kw):
    base = dict(scenarios=["friction_variation"], models=list(reproduce.MODELS), quick=True,
                results=tmp_path / "results", checkpoints=tmp_path / "ck", config_dir=CONFIG_DIR, progress=False)
    return reproduce.Settings(**{**base, **kw})


@pytest.mark.parametrize("quick", [False, True])
def test_every_model_differs_from_the_flow_config_only_where_it_should(quick, tmp_path):
    settings = _settings(tmp_path, quick=quick)
    reproduce.check_budgets(settings, "friction_variation")  # committed configs: one training budget
    flow = reproduce.model_config(settings, "flow", "friction_variation")[0].to_dict()
    expected = {"cvae": {"model"}, "diffusion": {"model", "sampling"}, "flow_short_history": {"data"},
                "flow_no_physics": {"model"}}
    for model, sections in expected.items():
        cfg = reproduce.model_config(settings, model, "friction_variation")[0].to_dict()
        assert cfg["name"] == f"{model}_friction_variation"
        differ = {k for k in flow if k != "name" and cfg[k] != flow[k]}
        assert differ <= sections, (model, differ)
        assert cfg["train"] == flow["train"] and cfg["physics"] == flow["physics"]
    ablation = reproduce.model_config(settings, "flow_short_history", "friction_variation")[0]
    assert ablation.data.history_steps == 2
    assert reproduce.model_config(settings, "flow_no_physics", "x")[0].model.use_physics is False


@pytest.mark.parametrize("override, key", [({"train": {"stage1_epochs": 99}}, "train.stage1_epochs"),
                                           ({"physics": {"substeps": 3}}, "physics.substeps"),
                                           ({"data": {"history_steps": 2}}, "data.history_steps")])
def test_unequal_budget_or_data_is_refused(override, key, tmp_path):
    configs = tmp_path / "configs"
    shutil.copytree(CONFIG_DIR, configs)
    raw = yaml.safe_load((configs / "cvae_tiny.yaml").read_text())
    (configs / "cvae_tiny.yaml").write_text(yaml.safe_dump({**raw, **override}))
    with pytest.raises(reproduce.ReproduceError, match=key.replace(".", r"\.")):
        reproduce.check_budgets(_settings(tmp_path, config_dir=configs), "friction_variation")


@pytest.mark.parametrize("argv, message", [
    (["--models", "flow,gan"], "unknown model"),
    (["--scenarios", "moon"], "unknown scenario"),
    (["--data", "friction_variation"], "SCENARIO=FOLDER"),
    (["--data", "friction_variation={missing}"], "need robot.yaml"),
    (["--scenarios", "friction_variation", "--data", "actuation_disturbance=x"], "does not run"),
    (["--samples", "1"], "--samples"),
    (["--test-seed", "0"], "--test-seed 0 equals --seed"),
    (["--scenarios", "friction_variation", "--test-data", "actuation_disturbance=x"], "does not run"),
])
def test_bad_arguments_exit_2_with_a_message(argv, message, tmp_path, capsys):
    argv = [a.replace("{missing}", str(tmp_path / "nothing")) for a in argv]
    try:
        code = reproduce.main([*argv, "--results", str(tmp_path / "r"), "--config-dir", str(CONFIG_DIR), "--quick"])
    except SystemExit as exc:  # argparse's own refusals
        code = exc.code
    assert code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "r").exists()  # nothing written


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """robot.yaml + train/dev/test: two commands, synthetic random-walk bags at 20 Hz, 6 s."""
    root = tmp_path_factory.mktemp("reproduce") / "synthetic"
    for seed, (split, repeats) in enumerate((("train", 2), ("dev", 1), ("test", 2))):
        write_split(root / split, repeats=repeats, steps=120, seed=seed)
    return root


@pytest.mark.slow  # tens of seconds: out of make test-fast, in make test
def test_quick_reproduction_end_to_end(dataset, tmp_path, capsys):
    results, checkpoints = tmp_path / "results", tmp_path / "ck"
    argv = ["--quick", "--scenarios", "friction_variation", "--models", ",".join(HEADS), "--data",
            f"friction_variation={dataset}", "--results", str(results), "--checkpoints", str(checkpoints),
            "--samples", "4", "--config-dir", str(CONFIG_DIR), "--no-progress"]
    assert reproduce.main(argv) == 0
    out = capsys.readouterr().out
    for model in HEADS:
        folder = results / f"{model}_friction_variation"
        assert f"{model}_friction_variation: trained and evaluated" in out
        assert (checkpoints / f"{model}_friction_variation.pt").is_file()
        metrics = json.loads((folder / "metrics.json").read_text())
        assert metrics["model"] == model and set(metrics["mean"]) >= {"one_step", "5s"}
        timing = json.loads((folder / "timing.json").read_text())
        assert all(timing[k] > 0 for k in TIMING_KEYS), timing
        assert timing["n_samples"] == 64 and timing["horizon_steps"] == 20
        training = json.loads((folder / "training.json").read_text())
        assert training["model_type"] == model and training["parameters"] == timing["n_params"]
        assert set(training["physics_fit"]["params"]) >= {"stiffness_scale", "surface_friction_scale"}
        assert yaml.safe_load((folder / "config.yaml").read_text())["model"]["type"] == model
        assert sorted(folder.glob("fig_rollout_*.png")) and sorted(folder.glob("ensembles_*.npz"))
    assert (results / "physics_friction_variation" / "metrics.json").is_file()
    # The tables hold our numbers for every model (Tables II, III, V) beside the paper's.
    summary = json.loads((results / "tables.json").read_text())
    for model in HEADS:
        entry = summary[f"{model}_friction_variation"]
        assert entry["mean"]["5s"]["es_mm"] > 0 and entry["timing"]["rollout_5s_s"] > 0
    text = (results / "README-tables.md").read_text()
    table2 = text.split("## Table II")[1].split("## Table III")[0]
    rows = [r for r in table2.splitlines() if r.startswith("| Internal friction") or r.startswith("| |")]
    assert sum("| ours |" in r and "not run" not in r for r in rows) == 3
    assert "paper" in table2 and (results / "fig_fans_side_by_side.png").is_file()
    tuning = (results / "tuning.md").read_text()
    for model in HEADS:
        assert f"## {model}: 1 configuration(s) tried" in tuning
    # A second run finds everything done and only regenerates the tables.
    mtime = (results / "flow_friction_variation" / "metrics.json").stat().st_mtime_ns
    assert reproduce.main(argv) == 0
    out = capsys.readouterr().out
    assert all(f"{model}_friction_variation: skipped" in out for model in HEADS)
    assert (results / "flow_friction_variation" / "metrics.json").stat().st_mtime_ns == mtime
    assert len(json.loads((results / "tuning.json").read_text())["entries"]) == 3
    # --retime re-measures Table V's timings of finished models and trains nothing.
    assert reproduce.main(argv + ["--retime", "--models", "flow,flow_no_physics"]) == 0
    out = capsys.readouterr().out
    assert "flow_friction_variation: retimed" in out
    assert "flow_no_physics_friction_variation: not retimed (no results)" in out
    assert not (checkpoints / "flow_no_physics_friction_variation.pt").exists()
    timing = json.loads((results / "flow_friction_variation" / "timing.json").read_text())
    assert timing["source"].startswith("reproduce --retime") and timing["next_step_ms"] > 0
    assert timing["training_min"] > 0 and "load_avg_1min" in timing
    assert (results / "flow_friction_variation" / "metrics.json").stat().st_mtime_ns == mtime
    # Another test split (a held-out one): the checkpoints are kept, only the scoring is redone.
    heldout = write_split(tmp_path / "heldout" / "test", repeats=3, steps=120, seed=9)
    (heldout.parent / "dataset.yaml").write_text("seed: 7919\n")
    assert reproduce.main(argv + ["--models", "flow", "--test-data", f"friction_variation={heldout}"]) == 0
    assert "flow_friction_variation: evaluated" in capsys.readouterr().out
    metrics = json.loads((results / "flow_friction_variation" / "metrics.json").read_text())
    assert metrics["test_split"]["folder"] == str(heldout) and metrics["test_split"]["generator_seed"] == 7919
    assert metrics["mean"]["5s"]["floor_es_mm"] > 0
    physics = json.loads((results / "physics_friction_variation" / "metrics.json").read_text())
    assert physics["test_split"]["folder"] == str(heldout)


def test_generated_datasets_score_a_test_split_from_the_held_out_seed(tmp_path):
    """Train/dev from --seed in bags/<scenario>, the scored test split from --test-seed in
    bags/heldout_<scenario>; a held-out folder with another seed (or the training one) is refused."""
    bags = tmp_path / "bags"
    for folder, seed in ((bags / "quick_friction_variation", 0), (bags / "quick_heldout_friction_variation", 7919)):
        for split in ("train", "dev", "test"):
            write_split(folder / split, repeats=1, steps=60, seed=seed)
        (folder / "dataset.yaml").write_text(f"seed: {seed}\n")
    settings = _settings(tmp_path, bags=bags)
    data = reproduce.ensure_dataset(settings, "friction_variation", lambda m: None)
    test = reproduce.ensure_test_split(settings, "friction_variation", data, lambda m: None)
    assert data == bags / "quick_friction_variation" and test == bags / "quick_heldout_friction_variation" / "test"
    with pytest.raises(reproduce.ReproduceError, match="holds generator seed 7919"):
        reproduce.ensure_test_split(_settings(tmp_path, bags=bags, test_seed=11), "friction_variation", data,
                                    lambda m: None)
    (bags / "quick_friction_variation" / "dataset.yaml").write_text("seed: 7919\n")  # training saw that seed
    with pytest.raises(reproduce.ReproduceError, match="other than the training data's"):
        reproduce.ensure_test_split(settings, "friction_variation", data, lambda m: None)
