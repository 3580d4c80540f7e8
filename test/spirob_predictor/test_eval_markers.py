"""The physical protocol's scoring on marker observations: camera_node's markers read from the
bags, aligned to the joint-state stamps, occluded or unmatched markers excluded (they cannot
change a score), per-repeat RMSE and (0.556 mm)^2 regularisation through spirob-evaluate."""
import json

import numpy as np
import pytest

from spirob_description import default_robot, marker_positions
from spirob_msgs_py.bags import BagError, bag_writer, read_bag_markers
from spirob_msgs_py.codecs import ROSBAGS, encode_joint_state, encode_markers, encode_tendon_command
from spirob_msgs_py.topics import BAG_JOINT_STATES, BAG_TENDON_COMMAND, JOINT_STATE_TYPE
from spirob_predictor.evaluation import cli, protocol as P
from test_eval_support import RandomWalkForecaster, command_profile, simulate

ROBOT = default_robot()
M = len(ROBOT.marker_links)


def _write(folder, t, q, u, xy=None, valid=None, skip=(), ids=None):
    """A camera-style bag: joint states, commands and (unless xy is None) markers per frame;
    frames in ``skip`` have no markers message (unmatched)."""
    names = list(ROBOT.joint_names)
    with bag_writer(folder) as bag:
        bag.add_topic(BAG_JOINT_STATES, JOINT_STATE_TYPE)
        bag.add_topic(BAG_TENDON_COMMAND, JOINT_STATE_TYPE)
        for k in range(len(t)):
            ns = int(round(t[k] * 1e9))
            bag.write_message(BAG_TENDON_COMMAND, ns, encode_tendon_command(t[k], u[k], factory=ROSBAGS))
            bag.write_message(BAG_JOINT_STATES, ns, encode_joint_state(t[k], names, q[k], factory=ROSBAGS))
            if xy is not None and k not in skip:
                bag.write_message("/spirob/markers", ns, encode_markers(
                    t[k], xy[k], np.arange(M) if ids is None else ids, valid[k], factory=ROSBAGS))
    return folder


def _split(root, garbage: float, repeats=4, steps=120, seed=0):
    """Two commands x repeats; markers = the true marker positions, 15 % occluded (their xy set
    to ``garbage``), and frame 50 of every bag without a markers message."""
    rng = np.random.default_rng(seed)
    occlusion = np.random.default_rng(99)
    t = 100.0 + np.arange(steps) * 0.05
    for kind, stem in enumerate(("curl", "chirp")):
        u = command_profile(kind, steps)
        for r in range(repeats):
            q = simulate(u, rng)
            valid = occlusion.random((steps, M)) > 0.15
            xy = np.where(valid[..., None], marker_positions(q, ROBOT), garbage)
            _write(root / f"{stem}_r{r:02d}", t, q, u, xy, valid, skip={50})
    ROBOT.save_yaml(root.parent / "robot.yaml")
    return root


def test_markers_are_read_by_id_and_aligned_to_the_joint_states(tmp_path):
    t = np.arange(6) * 0.05
    q = np.zeros((6, 23))
    u = np.ones((6, 2))
    xy = np.arange(6 * M * 2, dtype=float).reshape(6, M, 2) * 1e-3
    valid = np.ones((6, M), bool)
    valid[2, 3] = False
    ids = np.arange(M)[::-1]  # published in another order: read back by id
    bag = _write(tmp_path / "b", t, q, u, xy[:, ::-1], valid[:, ::-1], skip={4}, ids=ids)
    markers = read_bag_markers(bag)
    assert np.array_equal(markers.ids, np.arange(M)) and len(markers.t) == 5
    ex, = P.load_executions(tmp_path, ROBOT, progress=False, markers=True)
    assert ex.markers.shape == (6, M, 2) and ex.marker_valid.shape == (6, M)
    assert not ex.marker_valid[4].any()  # no markers message at that stamp: unobserved, not interpolated
    assert not ex.marker_valid[2, 3] and ex.marker_valid[2].sum() == M - 1
    assert np.allclose(ex.markers[1], xy[1]) and np.all(ex.markers[2, 3] == 0.0)


def test_a_bag_without_markers_or_with_changing_ids_is_refused(tmp_path):
    t, q, u = np.arange(4) * 0.05, np.zeros((4, 23)), np.ones((4, 2))
    with pytest.raises(BagError, match="no markers topic"):
        read_bag_markers(_write(tmp_path / "none", t, q, u))
    with pytest.raises(ValueError, match="marker ids"):
        ex = _write(tmp_path / "split" / "ids", t, q, u, np.zeros((4, M, 2)), np.ones((4, M), bool),
                    ids=np.arange(M) + 1)
        P.load_executions(ex.parent, ROBOT, progress=False, markers=True)


def _evaluate(split, out, *extra):
    argv = ["--checkpoint", "ckpt.pt", "--data", str(split), "--out", str(out), "--samples", "32", "--queries", "3",
            "--no-progress", "--no-figures", "--horizon", "4", "--observations", "markers", "--cov-reg-mm", "0.556",
            "--rmse-per-repeat", *extra]
    return cli.run(argv, loader=lambda *a: RandomWalkForecaster())


def test_occluded_markers_cannot_change_the_score(tmp_path):
    a = _split(tmp_path / "a" / "test", garbage=0.0)
    b = _split(tmp_path / "b" / "test", garbage=5.0)  # same data, 5 m of garbage where occluded
    assert _evaluate(a, tmp_path / "ra") == 0 and _evaluate(b, tmp_path / "rb") == 0
    ma, mb = (json.loads((tmp_path / r / "metrics.json").read_text()) for r in ("ra", "rb"))
    assert ma["observations"] == "markers" and ma["cov_reg_mm"] == 0.556 and ma["rmse_per_repeat"]
    for h in ("one_step", "1s", "2s", "4s"):
        assert ma["mean"][h] == mb["mean"][h]
    four = ma["mean"]["4s"]
    assert 0 < four["floor_es_mm"] and 0.6 < four["es_to_floor"] < 1.6  # the process itself, on markers
    links = tmp_path / "rl"
    assert cli.run(["--checkpoint", "c", "--data", str(a), "--out", str(links), "--samples", "32", "--queries", "3",
                    "--no-progress", "--no-figures", "--horizon", "4"],
                   loader=lambda *a: RandomWalkForecaster()) == 0
    assert json.loads((links / "metrics.json").read_text())["mean"]["4s"]["es_mm"] != four["es_mm"]


def test_markers_requested_from_bags_without_them_exit_2(tmp_path, capsys):
    from test_eval_support import write_split

    split = write_split(tmp_path / "s" / "test", repeats=3, steps=120)
    assert _evaluate(split, tmp_path / "r") == 2
    assert "no markers topic" in capsys.readouterr().err
