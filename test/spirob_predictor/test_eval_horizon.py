"""ES / D / S90 / floor against horizon from spirob-evaluate's ensemble archives."""
import json

import numpy as np

from spirob_predictor.evaluation import horizon
from spirob_predictor.evaluation import floor
from spirob_predictor.evaluation.metrics import energy_score_mm, s90_pct


def write_ensembles(folder, predicted, measured, dt=1 / 60):
    folder.mkdir(parents=True)
    t = np.arange(predicted.shape[1]) * dt
    np.savez_compressed(folder / "ensembles_curl.npz", predicted=predicted, measured=measured, t=t)


def test_curves_figure_and_json(tmp_path):
    rng = np.random.default_rng(0)
    measured = rng.normal(size=(6, 20, 23, 2)) * 1e-3
    good = measured.mean(0) + rng.normal(size=(8, 20, 23, 2)) * 1e-3
    bad = good + 0.05  # 50 mm off everywhere
    write_ensembles(tmp_path / "good", good, measured)
    write_ensembles(tmp_path / "bad", bad, measured)
    out = tmp_path / "fig"
    assert horizon.main(["--out", str(out), "--stride", "5", f"good={tmp_path / 'good'}", f"bad={tmp_path / 'bad'}"]) == 0
    data = json.loads((out / "es_vs_horizon.json").read_text())
    assert data["good"]["t_s"] == [5 / 60, 10 / 60, 15 / 60, 20 / 60]
    assert abs(data["good"]["es_mm"][-1] - energy_score_mm(good, measured)) < 1e-9
    assert all(b > g + 20 for g, b in zip(data["good"]["es_mm"], data["bad"]["es_mm"]))
    assert data["good"]["floor_es_mm"] == data["bad"]["floor_es_mm"]  # one split, one floor
    assert data["good"]["s90_pct"][-1] == s90_pct(good, measured) and data["bad"]["s90_pct"][-1] < 5.0
    assert data["good"]["floor_s90_pct"] == data["bad"]["floor_s90_pct"]
    assert data["good"]["floor_s90_pct"][1] == floor.leave_one_out_s90_pct(measured, {"h": 10})["h"]
    assert (out / "fig_es_vs_horizon.png").stat().st_size > 10_000


def test_folders_scored_on_different_splits_are_refused(tmp_path, capsys):
    rng = np.random.default_rng(1)
    write_ensembles(tmp_path / "a", rng.normal(size=(4, 10, 23, 2)), rng.normal(size=(5, 10, 23, 2)))
    write_ensembles(tmp_path / "b", rng.normal(size=(4, 10, 23, 2)), rng.normal(size=(5, 10, 23, 2)))
    assert horizon.main(["--out", str(tmp_path / "o"), f"a={tmp_path / 'a'}", f"b={tmp_path / 'b'}"]) == 2
    assert "another split" in capsys.readouterr().err
    assert horizon.main(["--out", str(tmp_path / "o"), f"a={tmp_path / 'missing'}"]) == 2
    assert "no ensembles" in capsys.readouterr().err
