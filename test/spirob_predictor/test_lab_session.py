"""lab_session without ROS: the execution plan, the configuration checks, the loader-rule check of
a recorded bag (on bags written with rosbags) and the CLI's argument errors. The live recording
itself runs in test/test_end_to_end_camera_predictor.py."""
from __future__ import annotations

import numpy as np
import pytest

from spirob_msgs_py.bags import write_execution_bag
from spirob_predictor.apps.lab_session import (IrregularRecording, LabSessionError, SessionConfig, check_recording,
                                          main, plan_executions)

DT = 0.05


def _bag(folder, t, with_velocity=True):
    q = np.zeros((t.size, 23)) + np.linspace(0, 0.1, t.size)[:, None]
    u = np.ones((t.size, 2))
    write_execution_bag(folder, t, q, u, qdot=np.zeros_like(q) if with_velocity else None)
    return folder


def _config(tmp_path, **kw):
    return SessionConfig(tmp_path / "ds", **{"n_train": 1, "n_dev": 1, "n_test": 0, "duration_s": 2.0, **kw})


def test_plan_cycles_train_profiles_and_repeats_test_profiles(tmp_path):
    plan = plan_executions(_config(tmp_path, n_train=4, n_dev=2, n_test=4, seed=3))
    names = [(p.split, p.name, p.repeat) for p in plan]
    assert names == [("train", "000_hw_train_1", 0), ("train", "001_hw_train_2", 0), ("train", "002_hw_train_3", 0),
                     ("train", "003_hw_train_1", 1), ("dev", "000_hw_train_1", 0), ("dev", "001_hw_train_2", 0),
                     ("test", "000_hw_test_1", 0), ("test", "001_hw_test_1", 1), ("test", "002_hw_test_2", 0),
                     ("test", "003_hw_test_2", 1)]
    seeds = [p.seed for p in plan]
    assert len(set(seeds)) == len(seeds)  # every execution its own simulated robot draw
    assert seeds == [p.seed for p in plan_executions(_config(tmp_path, n_train=4, n_dev=2, n_test=4, seed=3))]
    assert seeds != [p.seed for p in plan_executions(_config(tmp_path, n_train=4, n_dev=2, n_test=4, seed=4))]


@pytest.mark.parametrize("kw, shown", [({"rate_hz": 0.0}, "rate_hz must be finite and > 0, got 0.0"),
                                       ({"n_train": -1}, "n_train must be an integer >= 0, got -1"),
                                       ({"n_train": 0, "n_dev": 0}, "nothing to record"),
                                       ({"domain_id": 300}, "domain_id must be in 0..232, got 300"),
                                       ({"duration_s": 0.1}, "fewer than 3 frames")])
def test_bad_config_says_what(tmp_path, kw, shown):
    with pytest.raises(ValueError, match=shown):
        _config(tmp_path, **kw)


def test_check_recording_applies_the_loaders_rules(tmp_path):
    cfg = _config(tmp_path)
    t = 100.0 + np.arange(60) * DT
    report = check_recording(_bag(tmp_path / "good", t), cfg, profile_start_s=t[10])
    assert report.frames == 60 and report.dt_s == pytest.approx(DT, rel=1e-6)
    dropped = np.delete(t, 30)  # one camera frame lost
    with pytest.raises(IrregularRecording, match="irregular sampling: interval 29 is 100.000 ms"):
        check_recording(_bag(tmp_path / "dropped", dropped), cfg, profile_start_s=t[10])
    with pytest.raises(IrregularRecording, match="starts 0.50 s after the profile"):
        check_recording(_bag(tmp_path / "late", t), cfg, profile_start_s=t[0] - 0.5)
    with pytest.raises(IrregularRecording, match="after the profile start, expected 2 s"):
        check_recording(_bag(tmp_path / "short", t), cfg, profile_start_s=t[-1] - 1.0)
    with pytest.raises(IrregularRecording, match="expected 50.000 ms"):
        check_recording(_bag(tmp_path / "rate", 100.0 + np.arange(60) / 60.0), cfg, profile_start_s=100.0)
    with pytest.raises(LabSessionError, match="does not exist") as err:
        check_recording(tmp_path / "missing", cfg, profile_start_s=0.0)
    assert not isinstance(err.value, IrregularRecording)  # recording again cannot fix it


def test_cli_argument_errors_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--out", str(tmp_path / "a"), "--train", "-1", "--dev", "1", "--test", "0"])
    assert exit_info.value.code == 2 and "expected an integer >= 0, got -1" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:
        main(["--out", str(tmp_path / "a"), "--train", "1", "--dev", "1", "--test", "0", "--rate-hz", "nan"])
    assert exit_info.value.code == 2 and "rate_hz must be finite" in capsys.readouterr().err
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    with pytest.raises(SystemExit) as exit_info:
        main(["--out", str(tmp_path / "full"), "--train", "1", "--dev", "1", "--test", "0"])
    assert exit_info.value.code == 2 and "exists and is not empty" in capsys.readouterr().err
