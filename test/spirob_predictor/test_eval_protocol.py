"""The prediction protocol on synthetic bags: grouping by command, one-step queries from each
repeat's own history, the 5-s rollout from the mean history, metrics per horizon."""
import builtins

import numpy as np
import pytest
import torch

from spirob_description import default_robot
from spirob_predictor.evaluation import protocol as P
from test_eval_support import DT, HISTORY, RandomWalkForecaster, command_profile, write_split


@pytest.fixture(scope="module")
def split(tmp_path_factory):
    return write_split(tmp_path_factory.mktemp("eval") / "synthetic" / "test", repeats=4, steps=130)


@pytest.fixture(scope="module")
def groups(split):
    return P.group_by_command(P.load_executions(split, default_robot(), progress=False))


def test_groups_by_command_arrays_without_reading_the_sidecar(split, monkeypatch):
    real_open = builtins.open

    def guarded_open(file, *args, **kwargs):
        assert "execution.yaml" not in str(file), "the predictor side opened execution.yaml"
        return real_open(file, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", guarded_open)
    groups = P.group_by_command(P.load_executions(split, default_robot(), progress=False))
    assert [g.label for g in groups] == ["chirp", "curl"]  # folder order: chirp_r00.. first
    assert [len(g.executions) for g in groups] == [4, 4]
    assert np.allclose(groups[1].u, command_profile(0, 130))
    assert groups[0].dt == pytest.approx(DT) and groups[0].t[0] == 0.0


def test_group_labels_come_from_folder_names_without_repeat_numbers():
    t = np.arange(40) * DT  # the two commands part after 1 s
    ex = [P.Execution(name, t, np.zeros((40, 23)), command_profile(kind, 40))
          for name, kind in (("000_curl", 0), ("001_curl_chirp", 1), ("002_curl", 0), ("003_curl_chirp", 1))]
    assert [g.label for g in P.group_by_command(ex)] == ["curl", "curl_chirp"]


def test_identical_prefixes_do_not_merge_commands():
    t = np.arange(50) * DT
    u = command_profile(0, 50)
    late = u.copy()
    late[-1] += 1e-6  # identical except the last sample
    ex = [P.Execution("a_1", t, np.zeros((50, 23)), u), P.Execution("a_2", t, np.zeros((50, 23)), late),
          P.Execution("a_3", t, np.zeros((50, 23)), u)]
    groups = P.group_by_command(ex)
    assert [len(g.executions) for g in groups] == [2, 1]
    assert [g.label for g in groups] == ["command_1", "command_2"]  # both stems 'a': numbered


def test_rollout_starts_from_the_mean_history_under_nominal_commands(groups):
    seen = {}

    class Recording(RandomWalkForecaster):
        def rollout(self, q_hist, u_hist, u_future, n_samples, generator=None):
            seen.update(q_hist=q_hist.numpy(), u_hist=u_hist.numpy(), u_future=u_future.numpy())
            return super().rollout(q_hist, u_hist, u_future, n_samples, generator)

    g = groups[1]
    res = P.recursive_forecast(Recording(), g, horizon_steps=100, n_samples=8)
    s = HISTORY
    assert np.allclose(seen["q_hist"], g.q.mean(0)[1:s + 1], atol=1e-6)
    assert np.allclose(seen["u_hist"], g.u[:s], atol=1e-6)
    assert np.allclose(seen["u_future"], g.u[s:s + 100], atol=1e-6)
    assert res.predicted_q.shape == (8, 100, 23) and res.measured_q.shape == (4, 100, 23)
    assert np.array_equal(res.measured_q, g.q[:, s + 1:s + 101])
    assert res.t_s[0] == pytest.approx((s + 1) * DT)


def test_rollout_from_own_histories_starts_sample_k_from_repeat_k_mod_n(groups):
    seen = []

    class Recording(RandomWalkForecaster):
        def rollout(self, q_hist, u_hist, u_future, n_samples, generator=None):
            raise AssertionError("own histories are one rollout_each, not rollouts of K")

        def rollout_each(self, q_hist, u_hist, u_future, generator=None):
            seen.append((q_hist.numpy(), u_hist.numpy(), u_future.numpy()))
            return super().rollout_each(q_hist, u_hist, u_future, generator)

    g = groups[1]
    res = P.recursive_forecast(Recording(sigma_scale=1e-6), g, horizon_steps=20, n_samples=10, initial_history="own")
    s, n = HISTORY, g.q.shape[0]
    assert len(seen) == 1
    q_hist, u_hist, u_future = seen[0]
    assert np.allclose(q_hist, g.q[np.arange(10) % n, 1:s + 1], atol=1e-6)  # sample k: repeat k mod N
    assert np.allclose(u_hist, g.u[None, :s], atol=1e-6) and u_hist.shape == (10, s, 2)
    assert np.allclose(u_future, g.u[s:s + 20], atol=1e-6)
    first = g.q[np.arange(10) % n, s] + 2e-3 * (g.u[s, 0] - g.u[s, 1])  # (almost) no noise: q_s + drift
    assert np.allclose(res.predicted_q[:, 0], first, atol=1e-5)
    assert np.allclose(res.q_hist, g.q.mean(0)[1:s + 1])  # the figures still draw the mean history
    with pytest.raises(ValueError, match="initial_history must be one of"):
        P.recursive_forecast(RandomWalkForecaster(), g, horizon_steps=20, n_samples=4, initial_history="last")
    with pytest.raises(ValueError, match="initial_history must be one of"):
        P.ProtocolConfig(initial_history="median")
    with pytest.raises(ValueError, match="at least one sample per repeat, got 3 samples for 4 repeats"):
        P.recursive_forecast(RandomWalkForecaster(), g, horizon_steps=20, n_samples=3, initial_history="own")


def test_the_true_process_from_own_histories_is_wider_early_and_scores_lower(tmp_path):
    """The repeats are already apart when the rollout starts; from their mean history even the
    true process is too narrow at first (D well under 1) and scores worse than from their own."""
    split = write_split(tmp_path / "synthetic" / "test", repeats=8, steps=130)
    groups = P.group_by_command(P.load_executions(split, default_robot(), progress=False))
    scores = {}
    for start in ("mean", "own"):
        config = P.ProtocolConfig(n_samples=64, n_queries=2, common_history_s=1.0, initial_history=start)
        scores[start] = P.evaluate_forecaster(RandomWalkForecaster(), groups, config, progress=False)[1]["1s"]
    assert scores["mean"].spread_ratio < 0.7 < 0.8 < scores["own"].spread_ratio < 1.25
    assert scores["own"].es_mm < scores["mean"].es_mm and scores["own"].s90_pct > scores["mean"].s90_pct + 10


def test_one_step_queries_use_each_repeats_own_history(groups):
    g = groups[0]
    idx = P.query_indices(HISTORY, g.q.shape[1], 5)
    res = P.one_step_queries(RandomWalkForecaster(sigma_scale=1e-6), g, idx, n_samples=4, max_batch=3)
    assert res.predicted_q.shape == (4, 4, len(idx), 23)
    # With (almost) no noise the prediction is each repeat's own q_t plus the drift.
    expected = g.q[:, idx] + 2e-3 * (g.u[idx, 0] - g.u[idx, 1])[None, :, None]
    assert np.allclose(res.predicted_q[0], expected, atol=1e-5)
    assert np.array_equal(res.measured_q, g.q[:, idx + 1])


def test_calibrated_forecaster_scores_better_than_an_overdispersed_one(groups):
    config = P.ProtocolConfig(n_samples=32, n_queries=8)
    good, mean_good = P.evaluate_forecaster(RandomWalkForecaster(), groups, config, progress=False)
    _, mean_wide = P.evaluate_forecaster(RandomWalkForecaster(sigma_scale=4.0), groups, config, progress=False)
    assert set(mean_good) == {"one_step", "1s", "2s", "5s"}
    one, wide = mean_good["one_step"], mean_wide["one_step"]
    assert one.es_mm < wide.es_mm and 75.0 < one.s90_pct < 99.0 and wide.s90_pct > 99.0
    assert np.isnan(one.spread_ratio)  # one repeat per one-step query: D undefined
    assert mean_wide["5s"].spread_ratio > 2.0 * mean_good["5s"].spread_ratio
    assert mean_good["1s"].es_mm < mean_good["5s"].es_mm  # errors grow with horizon
    assert good[0].rollout.predicted_q.shape == (32, 100, 23)


def test_seeded_evaluation_is_reproducible(groups):
    config = P.ProtocolConfig(n_samples=8, n_queries=3, seed=7)
    a = P.evaluate_forecaster(RandomWalkForecaster(), groups[:1], config, progress=False)[1]
    b = P.evaluate_forecaster(RandomWalkForecaster(), groups[:1], config, progress=False)[1]
    assert {h: m.to_dict() for h, m in a.items()} == {h: m.to_dict() for h, m in b.items()}


def test_mismatched_rate_and_short_recordings_are_refused(groups):
    with pytest.raises(ValueError, match="sampled every 0.05000 s, the forecaster every 0.01667 s"):
        P.evaluate_group(RandomWalkForecaster(dt=1 / 60), groups[0], P.ProtocolConfig(n_samples=4))
    with pytest.raises(ValueError, match="cannot hold a history of 10, start 10 and a horizon of 200"):
        P.recursive_forecast(RandomWalkForecaster(), groups[0], horizon_steps=200, n_samples=4)


def test_bad_forecaster_output_is_reported(groups):
    class Broken(RandomWalkForecaster):
        def rollout(self, q_hist, u_hist, u_future, n_samples, generator=None):
            out = super().rollout(q_hist, u_hist, u_future, n_samples, generator)
            out[0, 3, 4] = torch.nan
            return out

    with pytest.raises(ValueError, match="rollout returned NaN"):
        P.recursive_forecast(Broken(), groups[0], horizon_steps=20, n_samples=4)


def test_bad_splits_and_configs_are_refused(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        P.load_executions(tmp_path / "missing", default_robot())
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="no rosbag2 execution folder"):
        P.load_executions(tmp_path / "empty", default_robot())
    with pytest.raises(ValueError, match="n_samples must be >= 2"):
        P.ProtocolConfig(n_samples=1)
    with pytest.raises(ValueError, match=r"prefix_horizons_s must lie in \(0, 5.0\)"):
        P.ProtocolConfig(prefix_horizons_s=(6.0,))
    with pytest.raises(ValueError, match="lengths differ"):
        P.Execution("x", np.arange(3.0), np.zeros((4, 23)), np.zeros((3, 2)))


def test_recorded_repeats_are_aligned_on_the_command_onset():
    """Live recordings start at different offsets into one profile: aligned on the onset and
    compared with a tolerance they form one group per command, cut to a common length."""
    full = np.concatenate([np.full((20, 2), 1.0), command_profile(0, 130) + 1.0])  # hold, then the profile
    other = np.concatenate([np.full((20, 2), 1.0), command_profile(1, 130) + 1.0])
    ex = []
    for i, (u, offset) in enumerate([(full, 3), (full, 11), (other, 5), (full, 0), (other, 9)]):
        u_rec = u[offset:] + 0.01 * (i % 2)  # a recorded command: shifted, slightly off
        n = len(u_rec)
        ex.append(P.Execution(f"{i:03d}_{'curl' if u is full else 'chirp'}", np.arange(n) * DT,
                              np.full((n, 23), float(i)), u_rec))
    assert len(P.group_by_command(ex)) == 5  # exact equality: every shifted recording alone
    groups = P.group_by_command(ex, atol=0.05, align_onset_n=0.05)
    assert [g.label for g in groups] == ["curl", "chirp"]
    assert [len(g.executions) for g in groups] == [3, 2]
    for g in groups:
        lengths = {len(e.t) for e in g.executions}
        assert len(lengths) == 1  # one common length per group
        onsets = {P.command_onset(e.u, 0.05) for e in g.executions}
        assert len(onsets) == 1  # the onset on one index
        assert all(e.q[0, 0] == int(e.name[:3]) for e in g.executions)  # q cropped with its own u
    # A command that never changes is left as it is.
    flat = P.Execution("flat_1", np.arange(30) * DT, np.zeros((30, 23)), np.ones((30, 2)))
    assert len(P.align_on_command_onset([flat], 0.05)[0].t) == 30


def test_every_model_is_scored_from_the_common_history_whatever_its_own_length(groups):
    """The short-history ablation (L = 2) starts its rollout and one-step queries where the
    others do (the common 0.5-s history), not at its own L, so all score the same window."""
    config = P.ProtocolConfig(n_samples=4, horizon_s=1.0, prefix_horizons_s=(), n_queries=4, common_history_s=0.5)
    common = int(round(0.5 / DT))
    for length in (2, HISTORY, common + 5):
        ev = P.evaluate_group(RandomWalkForecaster(history_length=length), groups[0], config)
        expected = max(length, common)
        assert ev.rollout.start_index == expected
        assert ev.one_step.query_index[0] == expected
    with pytest.raises(ValueError, match="common_history_s"):
        P.ProtocolConfig(common_history_s=float("nan"))


def test_groups_are_labelled_by_their_profile_name():
    """lab_session's '<index>_<profile>' names, where the profile name itself ends in a number
    (hw_test_1, hw_test_2), label their groups by profile instead of colliding as 'hw_test'."""
    u1, u2 = np.ones((40, 2)), np.full((40, 2), 3.0)
    ex = [P.Execution(name, np.arange(40) * DT, np.zeros((40, 23)), u)
          for name, u in (("000_hw_test_1", u1), ("001_hw_test_1", u1), ("002_hw_test_2", u2), ("003_hw_test_2", u2))]
    assert [g.label for g in P.group_by_command(ex)] == ["hw_test_1", "hw_test_2"]
    reps = [P.Execution(f"curl_r{r}", np.arange(40) * DT, np.zeros((40, 23)), u1) for r in range(2)]
    assert [g.label for g in P.group_by_command(reps)] == ["curl"]  # repeat numbers still stripped
