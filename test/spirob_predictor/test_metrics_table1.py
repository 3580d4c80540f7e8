"""Table I metrics on synthetic ensembles with known answers."""
import numpy as np
import pytest

from spirob_predictor.evaluation import metrics as M


def _brute_force_es(pred: np.ndarray, meas: np.ndarray) -> float:
    """Eq. 13 by explicit double loops (mm), averaged over repeats."""
    k = pred.shape[0]

    def d(a, b):
        return np.sqrt(np.mean(np.sum((a - b) ** 2, -1)))

    spread = sum(d(pred[i], pred[j]) for i in range(k) for j in range(k) if i != j) / (2 * k * (k - 1))
    return 1e3 * np.mean([np.mean([d(pred[i], m) for i in range(k)]) - spread for m in meas])


def _bodies(rng, n, h=5, j=23, scale=0.01):
    """Random body positions around a fixed curve (m)."""
    base = np.stack([np.linspace(0, 0.3, j), 0.05 * np.sin(np.linspace(0, 3, j))], -1)
    return base[None, None] + scale * rng.standard_normal((n, h, j, 2))


def test_point_ensemble_on_observation_has_zero_es():
    rng = np.random.default_rng(0)
    obs = _bodies(rng, 1, h=7)
    pred = np.repeat(obs, 16, axis=0)
    assert M.energy_score_mm(pred, obs) == pytest.approx(0.0, abs=1e-12)
    assert M.shape_rmse_mm(pred, obs) == pytest.approx(0.0, abs=1e-12)


def test_fair_es_matches_brute_force_double_loop():
    rng = np.random.default_rng(1)
    pred, meas = _bodies(rng, 9, h=4), _bodies(rng, 3, h=4)
    assert M.energy_score_mm(pred, meas) == pytest.approx(_brute_force_es(pred, meas), rel=1e-10)


def test_es_chunking_matches_unchunked(monkeypatch):
    rng = np.random.default_rng(2)
    pred, meas = _bodies(rng, 12, h=6), _bodies(rng, 2, h=6)
    whole, ratio = M.energy_score_mm(pred, meas), M.spread_ratio(pred, meas)
    monkeypatch.setattr(M, "_CHUNK_BYTES", 1)  # one sample per chunk
    assert M.energy_score_mm(pred, meas) == pytest.approx(whole, rel=1e-12)
    assert M.spread_ratio(pred, meas) == pytest.approx(ratio, rel=1e-12)


def test_es_prefers_the_true_distribution_over_a_shifted_one():
    rng = np.random.default_rng(3)
    meas = _bodies(rng, 20)
    good, shifted = _bodies(rng, 32), _bodies(rng, 32) + np.array([0.01, 0.0])
    assert M.energy_score_mm(good, meas) < M.energy_score_mm(shifted, meas)


def test_shape_and_ee_of_a_known_offset():
    rng = np.random.default_rng(4)
    meas = _bodies(rng, 5)
    pred = _bodies(rng, 8)
    # Put the ensemble mean exactly at the measured mean plus a 3-4-5 mm offset.
    pred = pred - pred.mean(0) + meas.mean(0) + np.array([0.003, 0.004])
    assert M.shape_rmse_mm(pred, meas) == pytest.approx(5.0, rel=1e-9)
    assert M.ee_rmse_mm(pred, meas) == pytest.approx(5.0, rel=1e-9)
    tip_only = meas.mean(0, keepdims=True).repeat(8, 0)
    tip_only[:, :, -1] += np.array([0.0, 0.002])
    assert M.ee_rmse_mm(tip_only, meas) == pytest.approx(2.0, rel=1e-9)
    assert M.shape_rmse_mm(tip_only, meas) == pytest.approx(2.0 / np.sqrt(23), rel=1e-9)


def test_same_distribution_gives_unit_spread_ratio_and_nominal_coverage():
    rng = np.random.default_rng(5)
    pred, meas = _bodies(rng, 64, h=20), _bodies(rng, 64, h=20)
    m = M.forecast_metrics(pred, meas)
    assert m.spread_ratio == pytest.approx(1.0, abs=0.05)
    # Linear-interpolated 5/95 % quantiles of K samples cover 0.9 (K-1)/(K+1) in expectation
    # (87.2 % at K = 64); the sample-covariance ellipse covers slightly under 90 % (about 89 %).
    assert m.m90_pct == pytest.approx(90.0 * 63 / 65, abs=1.5)
    assert m.s90_pct == pytest.approx(89.0, abs=2.0)
    # A too-narrow ensemble is under-dispersed and under-covers.
    narrow = meas.mean(0) + 0.3 * (pred - pred.mean(0))
    m_narrow = M.forecast_metrics(narrow, meas)
    assert m_narrow.spread_ratio < 0.4 and m_narrow.s90_pct < 50.0 and m_narrow.m90_pct < 60.0


def test_s90_uses_the_regularised_covariance_for_a_point_ensemble():
    rng = np.random.default_rng(6)
    meas = _bodies(rng, 1, h=3)
    point = np.repeat(meas, 4, 0)
    # Measured 2 mm off in x: Mahalanobis (2 / 0.5)^2 = 16 > 4.605 -> outside; 1 mm: 4 -> inside.
    assert M.s90_pct(point + np.array([0.002, 0.0]), meas) == 0.0
    assert M.s90_pct(point + np.array([0.001, 0.0]), meas) == 100.0
    assert M.s90_pct(point + np.array([0.001, 0.0]), meas, cov_reg_mm=0.4) == 0.0


def test_valid_mask_ignores_unobserved_points():
    rng = np.random.default_rng(7)
    meas = _bodies(rng, 3, h=4)
    pred = _bodies(rng, 10, h=4)
    corrupted = meas.copy()
    corrupted[1, 2, 5] += 1.0  # a 1-m outlier
    valid = np.ones(meas.shape[:3], bool)
    valid[1, 2, 5] = False
    clean = M.forecast_metrics(pred, meas)
    masked = M.forecast_metrics(pred, corrupted, valid=valid)
    unmasked = M.forecast_metrics(pred, corrupted)
    assert unmasked.es_mm > 3 * clean.es_mm
    assert masked.es_mm == pytest.approx(clean.es_mm, rel=0.05)
    assert masked.spread_ratio == pytest.approx(clean.spread_ratio, rel=0.05)
    # Masking with all-True is the same as no mask.
    full = M.forecast_metrics(pred, meas, valid=np.ones_like(valid))
    assert full.es_mm == pytest.approx(clean.es_mm, rel=1e-12)


def test_masked_es_matches_brute_force_on_each_support():
    rng = np.random.default_rng(8)
    pred, meas = _bodies(rng, 6, h=3, j=4), _bodies(rng, 2, h=3, j=4)
    valid = np.ones(meas.shape[:3], bool)
    valid[0, 0, :2] = False
    expected = []
    for n in range(2):
        keep = valid[n]
        expected.append(_brute_force_es(pred[:, keep][:, None], meas[n:n + 1, keep][:, None]))
    assert M.energy_score_mm(pred, meas, valid) == pytest.approx(np.mean(expected), rel=1e-10)


def test_per_repeat_rmse_averages_each_repeats_error():
    meas = np.zeros((2, 1, 23, 2))
    meas[1] += 0.002
    pred = np.zeros((3, 1, 23, 2))
    assert M.shape_rmse_mm(pred, meas) == pytest.approx(np.sqrt(2.0), rel=1e-9)
    assert M.shape_rmse_mm(pred, meas, per_repeat=True) == pytest.approx(np.sqrt(8.0) / 2, rel=1e-9)


def test_undefined_spread_ratio_and_json_none():
    rng = np.random.default_rng(9)
    m = M.forecast_metrics(_bodies(rng, 4), _bodies(rng, 1))
    assert np.isnan(m.spread_ratio) and m.to_dict()["spread_ratio"] is None
    avg = M.ForecastMetrics.mean([m, M.ForecastMetrics(1, 2, 3, 1.5, 90, 80)])
    assert avg.spread_ratio == 1.5 and avg.shape_mm == pytest.approx((m.shape_mm + 1) / 2)


@pytest.mark.parametrize("pred_shape,meas_shape,match", [
    ((1, 2, 23, 2), (2, 2, 23, 2), "at least 2"),
    ((4, 2, 23, 2), (2, 3, 23, 2), "differ"),
    ((4, 2, 23), (2, 2, 23), "shape"),
])
def test_bad_shapes_are_refused(pred_shape, meas_shape, match):
    with pytest.raises(ValueError, match=match):
        M.energy_score_mm(np.zeros(pred_shape), np.zeros(meas_shape))


def test_nan_and_bad_masks_are_refused():
    pred, meas = np.zeros((4, 2, 23, 2)), np.zeros((2, 2, 23, 2))
    bad = meas.copy()
    bad[1, 0, 3, 1] = np.nan
    with pytest.raises(ValueError, match=r"non-finite value at index \(1, 0, 3, 1\)"):
        M.forecast_metrics(pred, bad)
    with pytest.raises(ValueError, match="bool"):
        M.forecast_metrics(pred, meas, valid=np.ones((2, 2, 23)))
    empty = np.ones((2, 2, 23), bool)
    empty[0] = False
    with pytest.raises(ValueError, match=r"repeat\(s\) \[0\] have no valid"):
        M.forecast_metrics(pred, meas, valid=empty)


def test_an_unobserved_link_gives_no_rmse_and_its_repeat_is_left_out():
    """Marker observations: a repeat whose tip marker was occluded throughout has no EE RMSE;
    per repeat, the others are averaged; with nothing observed the value is NaN, not an error."""
    rng = np.random.default_rng(7)
    pred, meas = _bodies(rng, 8, h=4), _bodies(rng, 3, h=4)
    valid = np.ones((3, 4, 23), bool)
    valid[1, :, -1] = False
    seen = M.ee_rmse_mm(pred, meas[[0, 2]], per_repeat=True)
    assert M.ee_rmse_mm(pred, meas, valid, per_repeat=True) == pytest.approx(seen, rel=1e-12)
    valid[:, :, -1] = False
    assert np.isnan(M.ee_rmse_mm(pred, meas, valid, per_repeat=True)) and np.isnan(M.ee_rmse_mm(pred, meas, valid))
    assert np.isfinite(M.forecast_metrics(pred, meas, valid).es_mm)
