"""Marker identities and the whole pipeline on synthetic frames: Hungarian assignment with
gating, identity kept through fast motion, chain acquisition without a known start, hidden
markers, lost/garbage frames, stamps and image sizes."""
import numpy as np
import pytest

from spirob_description import default_robot, forward_kinematics, marker_positions
from spirob_hardware.camera import (CameraPipeline, CameraPipelineConfig, FrameError, TrackerConfig,
                                    acquire_chain, assign_markers, flat_defaults)
from spirob_hardware.camera.synthetic import SyntheticCamera

ROBOT = default_robot()
SHAPE = np.linspace(0.3, 1.0, ROBOT.n_joints)


def curl(t, period_s=3.0, amplitude=0.5):
    """Curl to one side, uncurl and curl to the other: markers cross each other's old places."""
    return np.clip(amplitude * np.sin(2 * np.pi * t / period_s) * SHAPE, ROBOT.lower, ROBOT.upper)


def link_rms_mm(q, q_true):
    return 1e3 * np.sqrt(np.mean(np.sum((forward_kinematics(q) - forward_kinematics(q_true)) ** 2, -1)))


def test_assignment_is_one_to_one_and_gated():
    predicted = np.array([[0.0, 0.0], [1.0, 0.0], [50.0, 50.0]])
    detected = np.array([[0.9, 0.0], [2.5, 0.0], [100.0, 100.0]])
    index, distance = assign_markers(predicted, detected, gate=2.0)
    # Nearest-first would give detection 0 to marker 1 and leave marker 0 without one (2.5 >
    # gate); the joint assignment serves both. Marker 2 has nothing within the gate.
    np.testing.assert_array_equal(index, [0, 1, -1])
    np.testing.assert_allclose(distance[:2], [0.9, 1.5])
    assert np.isnan(distance[2])
    empty_index, _ = assign_markers(predicted, np.zeros((0, 2)), 2.0)
    assert np.all(empty_index == -1)


def test_chain_acquisition_names_the_markers_of_a_curled_robot():
    q = np.full(ROBOT.n_joints, 0.48)
    truth = marker_positions(q)
    order = np.random.default_rng(0).permutation(18)
    index = acquire_chain(truth[order], ROBOT, 3e-3)
    np.testing.assert_array_equal(order[index], np.arange(18))
    # With marker 6 missing, the walk skips it and names the rest.
    keep = np.array([k for k in range(18) if k != 6])
    index = acquire_chain(truth[keep], ROBOT, 3e-3)
    assert index[6] == -1
    np.testing.assert_array_equal(keep[index[index >= 0]], [k for k in range(18) if k != 6])


@pytest.mark.parametrize("hidden", [(), (4, 9, 15)], ids=["all", "three_hidden"])
def test_identity_and_accuracy_through_fast_motion(hidden):
    camera = SyntheticCamera()
    rng = np.random.default_rng(5)
    pipeline = CameraPipeline(camera.calibration, ROBOT)
    errors = []
    for k in range(70):  # 3.5 s at 20 Hz: tip markers move up to about 25 px per frame
        t = k / 20.0
        q_true = curl(t)
        frame = pipeline.process(camera.render(q_true, hidden=hidden, rng=rng), t)
        assert frame.ok, (k, frame.status)
        visible = np.setdiff1d(np.arange(18), hidden)
        assert frame.valid[visible].all(), (k, np.flatnonzero(~frame.valid))
        assert not frame.valid[list(hidden)].any()
        # Right identity: every valid marker is measured where that marker really is.
        err_px = np.linalg.norm(frame.marker_uv[frame.valid] - camera.marker_pixels(q_true)[frame.valid], axis=-1)
        assert err_px.max() < 0.5, (k, err_px.max())
        errors.append(link_rms_mm(frame.q, q_true))
    assert np.sqrt(np.mean(np.square(errors))) < (1.0 if not hidden else 3.0)
    assert max(errors) < (1.5 if not hidden else 3.0)


def test_velocity_is_the_backward_difference_of_good_frames():
    camera = SyntheticCamera()
    rng = np.random.default_rng(6)
    pipeline = CameraPipeline(camera.calibration, ROBOT)
    first = pipeline.process(camera.render(curl(0.3), rng=rng), 0.3)
    assert first.ok and first.qdot is None  # nothing to difference against yet
    second = pipeline.process(camera.render(curl(0.35), rng=rng), 0.35)
    np.testing.assert_allclose(second.qdot, (second.q - first.q) / 0.05, rtol=1e-12)
    lost = pipeline.process(np.zeros((480, 640), np.uint8), 0.4)
    assert not lost.ok and lost.qdot is None and not lost.valid.any()
    np.testing.assert_array_equal(lost.q, second.q)  # the last good estimate, flagged not ok
    third = pipeline.process(camera.render(curl(0.45), rng=rng), 0.45)
    assert third.ok
    np.testing.assert_allclose(third.qdot, (third.q - second.q) / 0.1, rtol=1e-12)


def test_known_start_configuration_and_recovery_after_garbage():
    camera = SyntheticCamera()
    rng = np.random.default_rng(7)
    q0 = curl(0.6)
    pipeline = CameraPipeline(camera.calibration, ROBOT, initial_q=q0)
    frame = pipeline.process(camera.render(q0, rng=rng), 0.0)
    assert frame.ok and frame.status == "tracking"
    for k, image in enumerate([rng.integers(0, 256, (480, 640), dtype=np.uint8),
                               np.full((480, 640), 255, np.uint8), np.zeros((480, 640), np.uint8)]):
        garbage = pipeline.process(image, 0.05 * (k + 1))
        assert not garbage.ok and garbage.status.startswith("lost")
        assert np.all(np.isnan(garbage.marker_xy))
    q_later = curl(1.0)  # moved a lot meanwhile: re-acquired from the base
    frame = pipeline.process(camera.render(q_later, rng=rng), 0.25)
    assert frame.ok and frame.n_valid == 18
    assert link_rms_mm(frame.q, q_later) < 1.0


def test_frames_the_pipeline_cannot_take_raise_frame_errors():
    pipeline = CameraPipeline()
    image = SyntheticCamera().render(np.zeros(23), rng=np.random.default_rng(0))
    pipeline.process(image, 1.0)
    with pytest.raises(FrameError, match="not after the previous"):
        pipeline.process(image, 1.0)
    with pytest.raises(FrameError, match="finite"):
        pipeline.process(image, float("nan"))
    with pytest.raises(FrameError, match="640x480 mono8"):
        pipeline.process(image[:240], 2.0)
    with pytest.raises(ValueError, match="outside the joint limits"):
        CameraPipeline(initial_q=np.full(23, 1.0))
    with pytest.raises(ValueError, match="23 finite angles"):
        CameraPipeline(initial_q=np.zeros(5))


def test_flat_settings_round_trip_and_unknown_names_are_refused():
    config = CameraPipelineConfig.from_flat(flat_defaults())
    assert config == CameraPipelineConfig()
    assert CameraPipelineConfig.from_flat({"tracker.gate_px": 20.0}).tracker.gate_px == 20.0
    with pytest.raises(ValueError, match="unknown camera pipeline setting 'tracker.gate'"):
        CameraPipelineConfig.from_flat({"tracker.gate": 1.0})
    with pytest.raises(ValueError, match="gate_px must be positive and finite, got -2"):
        TrackerConfig(gate_px=-2.0)
