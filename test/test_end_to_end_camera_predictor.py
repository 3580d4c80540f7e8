"""End to end in simulation: sim_node renders camera frames, camera_node reconstructs
joint states at 20 Hz, and predictor_node, with a checkpoint trained on bags of that same 20 Hz
pipeline (a tiny Flow, truncated source, trained here on a small dataset that
spirob_predictor.apps.lab_session records through sim_node -> camera_node -> recorder_node),
predicts from them. The recorded bags must be the camera's (20 Hz image stamps, not the sim's
60 Hz ground truth) and pass the training loader; the ensembles must be conditioned on the
reconstructed joint states (their stamps are camera stamps, the history is fed at the
checkpoint's rate without resampling) and finite."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray

from ros_helpers import NodeProcess, TestNode, diagnostic_values
from spirob_msgs_py.bags import read_bag_arrays
from spirob_msgs_py.codecs import decode_ensemble, ensemble_stamp_s, stamp_to_seconds
from spirob_msgs_py.qos import ensemble_qos, sensor_qos
from spirob_predictor.checkpoint import read_checkpoint
from spirob_predictor.apps.lab_session import SessionConfig, record_session
from spirob_predictor.training.cli import main as train_main

ROOT = Path(__file__).resolve().parents[1]
CAMERA_DT = 0.05
SIM_RATE_HZ = 60.0  # friction_variation's sample rate: the sim's steps
RECORD_S = 3.0  # commanded robot time per recorded execution


@pytest.fixture(scope="module")
def camera_dataset(tmp_path_factory) -> Path:
    """2 train + 1 dev executions recorded live through the camera pipeline (real time)."""
    root = tmp_path_factory.mktemp("e2e") / "camera_20hz"
    folders = record_session(SessionConfig(root, n_train=2, n_dev=1, n_test=0, seed=0, duration_s=RECORD_S,
                                           domain_id=int(os.environ["ROS_DOMAIN_ID"]), progress=False))
    assert [f.relative_to(root).as_posix() for f in folders] == \
        ["train/000_hw_train_1", "train/001_hw_train_2", "dev/000_hw_train_1"]
    return root


@pytest.fixture(scope="module")
def checkpoint_20hz(camera_dataset) -> Path:
    config = camera_dataset.parent / "flow_tiny_truncated.yaml"
    config.write_text(yaml.safe_dump({"base": str(ROOT / "config/train/flow_tiny.yaml"),
                                      "sampling": {"truncate": True}}))
    out = camera_dataset.parent / "flow_tiny_20hz.pt"
    assert train_main(["--config", str(config), "--data", str(camera_dataset), "--out", str(out),
                       "--debug", "--no-progress", "--threads", "1"]) == 0
    return out


def test_lab_session_records_the_camera_pipeline(camera_dataset, checkpoint_20hz):
    for bag in sorted(camera_dataset.glob("*/*/metadata.yaml")):
        arrays = read_bag_arrays(bag.parent, drop_before_first_command=True)
        np.testing.assert_allclose(np.diff(arrays.t), CAMERA_DT, atol=1e-6)  # image stamps, none dropped
        assert arrays.t[-1] - arrays.t[0] >= RECORD_S and np.isfinite(arrays.q).all()
        assert arrays.qdot is not None  # the camera's backward differences, in every recorded state
        assert np.ptp(arrays.u, axis=0).max() > 0.5  # the profile played during the recording
        sidecar = yaml.safe_load((bag.parent / "execution.yaml").read_text())
        assert sidecar["profile"] == bag.parent.name[4:] and sidecar["recording"]["frames"] == arrays.t.size
    checkpoint = read_checkpoint(checkpoint_20hz)
    assert checkpoint["dt"] == pytest.approx(CAMERA_DT, rel=1e-3)
    assert checkpoint["config"]["sampling"]["truncate"] is True


def accepted(diagnostics: list) -> int:
    """The joint states the predictor's latest diagnostics say it accepted (0 before any)."""
    reports = [s for s in diagnostic_values(diagnostics, "predictor_node") if "ensembles_published" in s]
    return int(reports[-1]["accepted_joint_states"]) if reports else 0


def test_reconstructed_joint_states_feed_the_predictor(checkpoint_20hz):
    sim_params = {"scenario": "friction_variation", "publish_camera": True, "camera_rate_hz": 20.0,
                  "real_time_factor": 1.0, "initial_tensions": [1.0, 1.0]}
    predictor_params = {"checkpoint": str(checkpoint_20hz), "K": 4, "horizon_s": 1.0, "period": 0.5, "threads": 1,
                        "diagnostics_period_s": 0.5}
    with TestNode("e2e_check") as test, \
            NodeProcess("predictor_node", predictor_params) as predictor, \
            NodeProcess("camera_node", {"rate_hz": 20.0, "image_reliability": "reliable"}) as camera:
        reconstructed = test.collect(JointState, "joint_states", sensor_qos())
        ensembles = test.collect(Float32MultiArray, "prediction/ensemble", ensemble_qos())
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", 50)
        test.spin_until(lambda: test.node.count_subscribers("/spirob/camera/image_raw") > 0
                        and test.node.count_subscribers("/spirob/joint_states") > 1, 30.0,
                        "camera and predictor subscriptions", predictor)
        with NodeProcess("sim_node", sim_params, extra_args=["-r", "joint_states:=sim/joint_states",
                                                              "-r", "markers:=sim/markers"]) as sim, \
                NodeProcess("command_player", {"profile": "hw_test_1"}) as player:  # held out from training
            test.spin_until(lambda: len(ensembles) >= 3, 60.0, "ensembles from reconstructed joint states", camera)
            # Its diagnostics come every 0.5 s, not with each ensemble: wait for one that counts the states.
            test.spin_until(lambda: accepted(diagnostics) >= 6, 10.0, "diagnostics counting the reconstructed states",
                            predictor)
            # The states the latest ensemble was conditioned on may still be in this node's queue
            # (its executor takes one message a spin, on a loaded host behind the ensembles).
            test.spin_until(lambda: bool(reconstructed) and ensemble_stamp_s(ensembles[-1])
                            <= stamp_to_seconds(reconstructed[-1].header.stamp) + 1e-6, 10.0,
                            "the reconstructed states the latest ensemble was conditioned on", camera)
            assert sim.running() and player.running() and predictor.running()
    camera_stamps = np.array([stamp_to_seconds(m.header.stamp) for m in reconstructed])
    assert len(camera_stamps) >= 6
    # 20 Hz reconstructions: a frame every 3 sim steps of 1/60 s, stamped with the image. On a
    # loaded host two things degrade it, and each node must say so: a sim behind real time drops
    # steps and its stamps skip them (sim_node's steps_dropped), and images lost between the sim
    # and camera_node leave camera periods out (camera_node's missed). Where neither reports
    # anything, every frame is one period after the last; otherwise frames are still in order, at
    # most at the camera rate, and whole sim steps apart. (The sim's stamps also jump once by its
    # start-up wait, StepPacer.startup_s, after its first frame: not whole steps.)
    sim = [s for s in diagnostic_values(diagnostics, "sim_node") if "steps_dropped" in s]
    cam = [s for s in diagnostic_values(diagnostics, "camera_node") if "last_stamp_s" in s]
    dropped = int(sim[-1]["steps_dropped"]) if sim else 0
    missed = int(cam[-1]["missed"]) if cam else 0
    exact = dropped == 0 and missed == 0
    spacing_steps = np.diff(camera_stamps) * SIM_RATE_HZ
    assert spacing_steps.min() > CAMERA_DT * SIM_RATE_HZ * 0.9 - 1e-3, spacing_steps  # in order, decimated
    np.testing.assert_allclose(spacing_steps[1:], np.round(spacing_steps[1:]), atol=0.05,
                               err_msg=f"frames must be whole sim steps apart (dropped {dropped}, missed {missed})")
    if exact:  # up to both reports: what either did after its last one is not known here
        until = min(float(sim[-1]["stamp_s"]) if sim else np.inf, float(cam[-1]["last_stamp_s"]) if cam else np.inf)
        known = camera_stamps[1:][camera_stamps[1:] <= until + 1e-6]
        np.testing.assert_allclose(np.diff(known), CAMERA_DT, atol=1e-3,
                                   err_msg="a camera period left out that neither node reported")
    for e in map(decode_ensemble, ensembles):
        assert e.positions.shape == (4, 20, 23, 2) and np.isfinite(e.positions).all()
        if exact:  # input at the checkpoint's rate: stamped with the reconstructed state itself
            assert np.abs(camera_stamps - e.stamp_s).min() < 1e-6, "ensemble not stamped with a reconstructed state"
        else:  # frames off the 20-Hz grid may be resampled onto it: a grid time, whole sim steps from a frame
            offset = (e.stamp_s - camera_stamps) * SIM_RATE_HZ
            assert camera_stamps.min() - 1e-6 <= e.stamp_s <= camera_stamps.max() + 1e-6, (dropped, e.stamp_s)
            assert np.abs(offset - np.round(offset)).min() < 0.01, (dropped, offset)
    last = [s for s in diagnostic_values(diagnostics, "predictor_node") if "ensembles_published" in s][-1]
    assert int(last["accepted_joint_states"]) >= 6
    assert not exact or "checkpoint's rate (20.0 Hz)" in last["resampling"], last["resampling"]
