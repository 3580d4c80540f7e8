"""The fair Energy Score (eq. 13) and the geometric training loss (eqs. 14-16)."""
from __future__ import annotations

import itertools

import torch

from spirob_predictor.training.losses import (GeometricLoss, body_distance, ee_distance, fair_energy_score,
                                              terminal_distance)


def test_point_ensemble_at_the_observation_scores_zero():
    obs = torch.randn(3, 7, 23, 2)
    pred = obs[None].expand(5, -1, -1, -1, -1)
    for dist in (body_distance, ee_distance, terminal_distance):
        assert fair_energy_score(pred, obs, dist).abs().max() < 1e-5
    loss = GeometricLoss({"body": 1, "ee": 1, "terminal": 1, "motion": 1}, 0.1, 0.2, 1 / 60)
    total, parts = loss(pred, obs, torch.randn(3, 23, 2))
    assert float(total) < 1e-4 and set(parts) == {"body", "ee", "terminal", "motion"}


def test_fair_estimator_equals_brute_force_double_loop():
    gen = torch.Generator().manual_seed(0)
    k, b = 4, 3
    pred, obs = torch.randn(k, b, 6, 23, 2, generator=gen), torch.randn(b, 6, 23, 2, generator=gen)
    got = fair_energy_score(pred, obs, body_distance)
    for j in range(b):
        def d(x, y):
            return float(torch.sqrt(((x - y) ** 2).sum(-1).mean()))
        first = sum(d(pred[i, j], obs[j]) for i in range(k)) / k
        second = sum(d(pred[i, j], pred[l, j]) for i, l in itertools.product(range(k), range(k)) if i != l)
        assert abs(float(got[j]) - (first - second / (2 * k * (k - 1)))) < 1e-5


def test_motion_distance_uses_the_observed_start_and_gradients_are_finite():
    obs = torch.zeros(2, 4, 23, 2)
    start = torch.zeros(2, 23, 2)
    pred = torch.zeros(3, 2, 4, 23, 2, requires_grad=True)
    loss = GeometricLoss({"motion": 1.0}, 1.0, 1.0, 0.5)
    total, parts = loss(pred, obs, start)
    assert set(parts) == {"motion"} and float(total.detach()) < 1e-4
    # Shifting the whole prediction by a constant moves only its first difference (from the start).
    shifted, _ = loss((pred + 1.0)[..., :1, :, :].expand(-1, -1, 4, -1, -1), obs, start)
    assert float(shifted.detach()) > 0.5
    pred2 = torch.randn(3, 2, 4, 23, 2, requires_grad=True)
    total, _ = GeometricLoss({"body": 1, "ee": 1, "terminal": 1, "motion": 1}, 1, 1, 0.1)(pred2, obs, start)
    total.backward()
    assert torch.isfinite(pred2.grad).all() and pred2.grad.abs().sum() > 0


def test_training_loss_and_evaluation_energy_score_agree_on_random_ensembles():
    """One Energy Score: the differentiable loss (torch, body distance) and the evaluation's
    energy_score_mm (numpy, float64) agree to 1e-6 mm on random ensembles of every shape."""
    import numpy as np

    from spirob_predictor.evaluation.metrics import energy_score_mm

    rng = np.random.default_rng(3)
    for k, h in ((2, 1), (5, 7), (16, 30)):
        pred = 0.02 * rng.standard_normal((k, h, 23, 2))  # metres, ~20 mm apart
        obs = 0.02 * rng.standard_normal((h, 23, 2))
        loss_mm = 1e3 * float(fair_energy_score(torch.as_tensor(pred)[:, None], torch.as_tensor(obs)[None],
                                                body_distance)[0])
        assert abs(loss_mm - energy_score_mm(pred, obs[None])) < 1e-6
