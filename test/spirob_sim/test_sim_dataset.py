"""spirob-dataset: bags per execution, splits, determinism, the unrecorded disturbance, bad input."""
import subprocess
import sys

import numpy as np
import pytest
import yaml

from spirob_description import RobotDescription, default_robot, get_profile
from spirob_msgs_py.bags import read_bag_arrays
from spirob_sim.dataset import main, plan_executions, simulate_execution
from spirob_sim.scenarios import load_scenario

SHORT = ["--duration", "0.5", "--no-progress", "--workers", "1"]


def _arrays(folder):
    return {p.relative_to(folder).as_posix(): read_bag_arrays(p)
            for p in sorted(folder.glob("*/*")) if (p / "metadata.yaml").is_file()}


def test_dataset_layout_and_same_seed_identical_bags(tmp_path):
    args = ["--scenario", "friction_variation", "--train", "2", "--dev", "1", "--test", "2", "--seed", "5", *SHORT]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    assert main([*args[:-2], "--workers", "2", "--out", str(tmp_path / "b")]) == 0
    a, b = _arrays(tmp_path / "a"), _arrays(tmp_path / "b")
    assert sorted(a) == ["dev/000_curl", "test/000_curl", "test/001_curl_chirp", "train/000_curl",
                         "train/001_curl_chirp"]
    assert sorted(a) == sorted(b)
    for name in a:
        assert a[name].q.shape == (30, 23) and a[name].u.shape == (30, 2)
        np.testing.assert_allclose(a[name].t, np.arange(30) / 60.0, atol=1e-9)
        np.testing.assert_array_equal(a[name].q, b[name].q)
        np.testing.assert_array_equal(a[name].u, b[name].u)
    assert RobotDescription.load_yaml(tmp_path / "a" / "robot.yaml").matches(default_robot())
    sidecar = yaml.safe_load((tmp_path / "a" / "test" / "001_curl_chirp" / "execution.yaml").read_text())
    assert sidecar["scenario"] == "friction_variation" and sidecar["profile"] == "curl_chirp"
    assert len(sidecar["hidden_parameters"]["joint_frictionloss_nm"]) == 23
    # Different executions of the same command got different hidden mechanics and motion.
    assert not np.allclose(a["train/000_curl"].q[-1], a["dev/000_curl"].q[-1], atol=1e-4)


def test_test_split_holds_independent_repeats_of_each_command():
    scenario = load_scenario("friction_variation")
    specs = plan_executions(scenario, 64, 16, 32, seed=0)
    test = [s for s in specs if s.split == "test"]
    assert {p: sum(s.profile == p for s in test) for p in scenario.profiles} == {"curl": 16, "curl_chirp": 16}
    assert len({s.seed for s in specs}) == len(specs)  # every execution independent
    assert len({(s.split, s.name) for s in specs}) == 112


def test_disturbance_is_not_in_the_bag(tmp_path):
    scenario = load_scenario("actuation_disturbance")
    assert main(["--scenario", "actuation_disturbance", "--out", str(tmp_path / "d"), "--train", "1", "--dev", "1",
                 "--test", "1", "--seed", "2", *SHORT]) == 0
    bag = read_bag_arrays(tmp_path / "d" / "train" / "000_uncurl_recurl")
    nominal = get_profile("uncurl_recurl")(np.arange(30) / 60.0)
    np.testing.assert_array_equal(bag.u, nominal)  # the bag holds the nominal command only
    spec = plan_executions(scenario, 1, 1, 1, seed=2)[0]
    execution = simulate_execution(scenario.__class__(**{**scenario.__dict__, "duration_s": 0.5}), spec)
    np.testing.assert_array_equal(execution.q, bag.q)
    assert np.abs(execution.applied - nominal).max() > 0.01  # ... while the cables pulled something else


def test_a_looped_scenario_plays_its_profile_again_at_each_end():
    import dataclasses

    scenario = load_scenario("friction_variation_looped")
    profile = get_profile("curl")
    assert scenario.loop_profile and scenario.duration_s == 2 * profile.duration_s
    spec = next(s for s in plan_executions(scenario, 1, 1, 1, seed=4) if s.profile == "curl")
    # Two samples either side of the restart at 6 s: the command drops back to the profile's start.
    short = dataclasses.replace(scenario, duration_s=6.05)
    u = simulate_execution(short, spec).u
    k = round(profile.duration_s * scenario.sample_rate_hz)
    np.testing.assert_array_equal(u[k], profile(np.zeros(1))[0])
    np.testing.assert_allclose(u[k - 1], profile(np.array([profile.duration_s - 1 / 60]))[0])
    assert u[k - 1, 0] - u[k, 0] > 1.0
    unlooped = simulate_execution(dataclasses.replace(short, loop_profile=False), spec).u
    np.testing.assert_array_equal(unlooped[:k], u[:k])
    np.testing.assert_array_equal(unlooped[k], profile(np.array([profile.duration_s]))[0])  # holds its end
    with pytest.raises(ValueError, match="loop_profile"):
        dataclasses.replace(scenario, loop_profile="yes")


@pytest.mark.parametrize("args, message", [
    (["--scenario", "no_such_scenario"], "unknown scenario"),
    (["--scenario", "friction_variation", "--train", "0"], "positive integer"),
    (["--scenario", "friction_variation", "--dev", "-3"], "positive integer"),
    (["--scenario", "friction_variation", "--test", "many"], "positive integer"),
])
def test_bad_arguments_exit_2_with_a_message(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as exit_info:
        main([*args, "--out", str(tmp_path / "x")])
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_existing_output_is_never_overwritten(tmp_path):
    out = tmp_path / "taken"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    result = subprocess.run([sys.executable, "-m", "spirob_sim.dataset", "--scenario", "friction_variation",
                             "--out", str(out), "--train", "1", "--dev", "1", "--test", "1"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert "not empty" in result.stderr
    assert [p.name for p in out.iterdir()] == ["keep.txt"] and (out / "keep.txt").read_text() == "precious"
