"""The floor of a split (each repeat scored against the other repeats of its command): its
definition, that a forecaster sampling the true process reaches it while a wrong one does not,
and that spirob-evaluate writes it beside es_mm (and the backfill recomputes the same)."""
import json
import math

import numpy as np
import pytest

from spirob_predictor.evaluation import cli, floor as F
from spirob_predictor.evaluation.metrics import energy_score_mm, mahalanobis_sq, s90_pct
from test_eval_support import RandomWalkForecaster, write_split


def _bodies(rng, n, h=6, j=23):
    return 0.01 * rng.standard_normal((n, h, j, 2))


def test_floor_is_each_repeat_against_the_others_by_brute_force():
    rng = np.random.default_rng(0)
    m = _bodies(rng, 5, h=8)

    def d(a, b):
        return np.sqrt(np.mean(np.sum((a - b) ** 2, -1)))

    def loo(steps):
        scores = []
        for i in range(5):
            others = [m[j, :steps] for j in range(5) if j != i]
            k = len(others)
            spread = sum(d(a, b) for a in others for b in others) / (2 * k * (k - 1))  # d(a, a) = 0
            scores.append(np.mean([d(o, m[i, :steps]) for o in others]) - spread)
        return 1e3 * np.mean(scores)

    got = F.leave_one_out_es_mm(m, {"short": 3, "full": 8})
    assert got["short"] == pytest.approx(loo(3), rel=1e-10) and got["full"] == pytest.approx(loo(8), rel=1e-10)
    assert got["full"] == pytest.approx(np.mean([energy_score_mm(np.delete(m, i, 0), m[i:i + 1]) for i in range(5)]))


def test_floor_of_complete_repeats_equals_the_masked_score_of_each_against_the_others():
    """The pairwise-matrix form used without a mask agrees with N separate energy_score_mm calls
    (the masked path, every point valid) on bodies far from the origin, as a curled arm is."""
    rng = np.random.default_rng(3)
    m = 0.25 + _bodies(rng, 40, h=30) + 0.002 * rng.standard_normal((40, 1, 1, 2))
    steps = {"1": 1, "short": 7, "full": 30}
    fast = F.leave_one_out_es_mm(m, steps)
    masked = F.leave_one_out_es_mm(m, steps, np.ones(m.shape[:3], bool))
    for name in steps:
        assert fast[name] == pytest.approx(masked[name], rel=1e-9, abs=1e-9)
    assert math.isnan(F.leave_one_out_es_mm(m[:2], steps)["full"])


def test_floor_needs_three_repeats_and_a_valid_window():
    rng = np.random.default_rng(1)
    assert math.isnan(F.leave_one_out_es_mm(_bodies(rng, 2), {"5s": 6})["5s"])
    with pytest.raises(ValueError, match="window holds 6"):
        F.leave_one_out_es_mm(_bodies(rng, 4), {"5s": 7})
    with pytest.raises(ValueError, match=r"\[N, H, J, 2\]"):
        F.leave_one_out_es_mm(np.zeros((4, 6, 23)), {"5s": 6})


def test_a_model_of_the_true_distribution_reaches_the_floor_and_a_wrong_one_does_not():
    """Repeats and the calibrated ensemble come from one distribution: ES / floor ~ 1; an
    overdispersed or biased ensemble lies well above it."""
    rng = np.random.default_rng(2)
    centre = 0.01 * rng.standard_normal((6, 23, 2))
    draw = lambda n, scale=1.0, shift=0.0: centre + shift + 0.004 * scale * rng.standard_normal((n, 6, 23, 2))  # noqa: E731
    repeats = draw(12)
    floor = F.leave_one_out_es_mm(repeats, {"h": 6})["h"]
    true = energy_score_mm(draw(256), repeats)
    assert true / floor == pytest.approx(1.0, abs=0.08)
    assert energy_score_mm(draw(256, scale=3.0), repeats) / floor > 1.3
    assert energy_score_mm(draw(256, shift=0.006), repeats) / floor > 1.3


def test_floor_s90_is_each_repeat_inside_the_others_ellipse_and_near_90_for_a_gaussian():
    """By brute force on a few repeats; a Gaussian process's own S90 lies a little under 90 % (the
    others only estimate its covariance), which is why a model's S90 is read beside the split's."""
    rng = np.random.default_rng(3)
    m = _bodies(rng, 5, h=8)
    inside = [(mahalanobis_sq(np.delete(m, i, 0)[:, :4], m[i:i + 1, :4], 0.5) <= 4.605).mean() for i in range(5)]
    got = F.leave_one_out_s90_pct(m, {"short": 4}, cov_reg_mm=0.5)["short"]
    assert got == pytest.approx(100.0 * np.mean(inside), rel=1e-12)
    assert got == pytest.approx(np.mean([s90_pct(np.delete(m, i, 0)[:, :4], m[i:i + 1, :4]) for i in range(5)]))
    gaussian = F.leave_one_out_s90_pct(_bodies(rng, 40), {"h": 6}, cov_reg_mm=0.0)["h"]
    assert 85.0 < gaussian < 90.0
    assert math.isnan(F.leave_one_out_s90_pct(_bodies(rng, 2), {"h": 6})["h"])


def test_attach_floor_writes_floor_and_ratio_beside_es():
    metrics = {"commands": {c: {"metrics": {"one_step": {"es_mm": 0.1}, "5s": {"es_mm": es}}}
                            for c, es in (("a", 20.0), ("b", 30.0))},
               "mean": {"one_step": {"es_mm": 0.1}, "5s": {"es_mm": 25.0}}}
    F.attach_floor(metrics, {"a": {"5s": 10.0}, "b": {"5s": 15.0}})
    assert metrics["commands"]["a"]["metrics"]["5s"] == {"es_mm": 20.0, "floor_es_mm": 10.0, "es_to_floor": 2.0}
    assert metrics["mean"]["5s"]["floor_es_mm"] == 12.5 and metrics["mean"]["5s"]["es_to_floor"] == 2.0
    assert "floor_es_mm" not in metrics["mean"]["one_step"]  # no floor for one-step queries
    F.attach_floor(metrics, {"a": {"5s": math.nan}, "b": {"5s": 15.0}})  # a 2-repeat command: None, not NaN
    assert metrics["commands"]["a"]["metrics"]["5s"]["floor_es_mm"] is None
    assert metrics["mean"]["5s"]["floor_es_mm"] == 15.0
    with pytest.raises(ValueError, match="'c'"):
        F.attach_floor(metrics, {"c": {"5s": 1.0}})
    F.attach_floor(metrics, {"a": {"5s": 10.0}, "b": {"5s": 15.0}}, {"a": {"5s": 88.0}, "b": {"5s": 92.0}})
    assert metrics["commands"]["b"]["metrics"]["5s"]["floor_s90_pct"] == 92.0
    assert metrics["mean"]["5s"]["floor_s90_pct"] == 90.0 and metrics["mean"]["5s"]["es_to_floor"] == 2.0


@pytest.fixture(scope="module")
def split(tmp_path_factory):
    folder = write_split(tmp_path_factory.mktemp("floor") / "synthetic" / "test", repeats=6, steps=120)
    (folder.parent / "dataset.yaml").write_text("scenario: {name: synthetic}\nseed: 7919\n")
    return folder


def _evaluate(split, out, sigma_scale):
    argv = ["--checkpoint", "ckpt.pt", "--data", str(split), "--out", str(out), "--samples", "64",
            "--queries", "2", "--no-progress", "--no-figures", "--threads", "1"]
    return cli.run(argv, loader=lambda *a: RandomWalkForecaster(sigma_scale=sigma_scale))


def test_evaluate_writes_the_floor_and_the_test_split(split, tmp_path):
    out = tmp_path / "flow_friction_variation"
    assert _evaluate(split, out, 1.0) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["test_split"] == {"folder": str(split), "split": "test", "generator_seed": 7919,
                                     "scenario": "synthetic", "n_executions": 12}
    for label, c in metrics["commands"].items():
        assert "floor_es_mm" not in c["metrics"]["one_step"]
        for h in ("1s", "2s", "5s"):
            cell = c["metrics"][h]
            assert cell["floor_es_mm"] > 0 and cell["es_to_floor"] == pytest.approx(cell["es_mm"] / cell["floor_es_mm"])
            assert 0.0 <= cell["floor_s90_pct"] <= 100.0
        with np.load(out / f"ensembles_{label}.npz") as data:  # the floor of exactly the scored window
            assert c["metrics"]["5s"]["floor_es_mm"] == pytest.approx(
                F.leave_one_out_es_mm(data["measured"], {"5s": 100})["5s"], rel=1e-12)
            assert c["metrics"]["5s"]["floor_s90_pct"] == pytest.approx(
                F.leave_one_out_s90_pct(data["measured"], {"5s": 100}, cov_reg_mm=metrics["cov_reg_mm"])["5s"],
                rel=1e-12)
    five = metrics["mean"]["5s"]
    assert five["floor_es_mm"] == pytest.approx(np.mean([c["metrics"]["5s"]["floor_es_mm"]
                                                         for c in metrics["commands"].values()]))
    assert 0.8 < five["es_to_floor"] < 1.25  # the synthetic process itself: at the floor
    assert "Floor (mm)" in (out / "table.md").read_text()
    wide = tmp_path / "wide"
    assert _evaluate(split, wide, 3.0) == 0
    wide_five = json.loads((wide / "metrics.json").read_text())["mean"]["5s"]
    assert wide_five["floor_es_mm"] == five["floor_es_mm"]  # a property of the split, not of the model
    assert wide_five["es_to_floor"] > 1.3


def test_backfill_recomputes_the_same_floor_from_the_split_and_refuses_another(split, tmp_path):
    out = tmp_path / "flow_friction_variation"
    assert _evaluate(split, out, 1.0) == 0
    written = json.loads((out / "metrics.json").read_text())
    stripped = json.loads(json.dumps(written))
    for block in [stripped["mean"], *(c["metrics"] for c in stripped["commands"].values())]:
        for cell in block.values():
            cell.pop("floor_es_mm", None), cell.pop("es_to_floor", None), cell.pop("floor_s90_pct", None)
    (out / "metrics.json").write_text(json.dumps(stripped))
    assert F.main([str(out)]) == 0
    again = json.loads((out / "metrics.json").read_text())
    for h in ("1s", "2s", "5s"):
        for key in ("floor_es_mm", "floor_s90_pct"):
            assert again["mean"][h][key] == pytest.approx(written["mean"][h][key], rel=1e-12)
    other = write_split(tmp_path / "other" / "test", repeats=5, steps=120, seed=3)
    with pytest.raises(ValueError, match="the metrics were computed on"):
        F.floors_from_result(out, data=other)
    assert F.main([str(tmp_path / "missing")]) == 2
    on_markers = dict(written, observations="markers")  # its floor needs the markers' validity
    (out / "metrics.json").write_text(json.dumps(on_markers))
    with pytest.raises(ValueError, match="scored on markers"):
        F.floors_from_result(out)


def test_heldout_results_get_their_own_table_with_seed_floor_and_ratio(split, tmp_path):
    from spirob_predictor.evaluation import tables

    results = tmp_path / "results"
    assert _evaluate(split, results / "heldout_flow_online_friction_variation", 1.0) == 0
    assert _evaluate(split, results / "flow_friction_variation", 3.0) == 0
    own, held = tables.collect_results(results), tables.collect_results(results, heldout=True)
    assert set(own) == {("flow", "friction_variation")} and set(held) == {("flow_online", "friction_variation")}
    text = tables.write_tables(results, results / "README-tables.md", figure=False).read_text()
    m = held[("flow_online", "friction_variation")].metrics["mean"]["5s"]
    assert (f"| Internal friction variation | Online Flow (shipped, its own sampling) | 7919 | 40 | 1 (0) | "
            f"{m['shape_mm']:.3f} | {m['ee_mm']:.3f} | {m['es_mm']:.3f} | {m['floor_es_mm']:.3f} | "
            f"{m['es_to_floor']:.2f} |") in text
    table_iii = text.split("## Table III")[1].split("## Table IV")[0]
    assert "Online Flow" not in table_iii  # held-out numbers stay out of the own-split tables
    assert "heldout_flow_online_friction_variation" in (results / "tables.json").read_text()
    assert f"Test splits: `{split}` (generator seed 7919)." in text  # under both tables: the same split here


def test_test_split_record_reads_both_dataset_yaml_layouts(tmp_path):
    split = tmp_path / "lab" / "test"
    (split / "x").mkdir(parents=True)
    (split / "x" / "metadata.yaml").write_text("")
    (split.parent / "dataset.yaml").write_text("scenario: friction_variation\nseed: 3\n")  # lab_session's
    assert cli.test_split_record(split) == {"folder": str(split), "split": "test", "generator_seed": 3,
                                            "scenario": "friction_variation", "n_executions": 1}
