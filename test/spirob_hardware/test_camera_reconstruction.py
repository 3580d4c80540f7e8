"""Joint-angle reconstruction through the FK: analytic Jacobian, accuracy with all markers and
with markers missing, joint limits, warm start, and checked settings."""
import numpy as np
import pytest

from spirob_description import default_robot, forward_kinematics, marker_positions
from spirob_hardware.camera import JointReconstructor, ReconstructorConfig

ROBOT = default_robot()
M_PER_PX = 1.1119e-3


def smooth_pose(rng, amplitude=0.45):
    """A curl whose bend varies smoothly along the body (what tendons produce)."""
    s = np.linspace(0, 1, ROBOT.n_joints)
    return np.clip(amplitude * (0.4 + 0.6 * s) * np.sign(rng.uniform(-1, 1)) + 0.05 * np.sin(6 * s + rng.uniform(0, 6)),
                   ROBOT.lower, ROBOT.upper)


def link_rms_mm(q, q_true):
    return 1e3 * np.sqrt(np.mean(np.sum((forward_kinematics(q) - forward_kinematics(q_true)) ** 2, -1)))


def test_marker_jacobian_matches_finite_differences():
    rec = JointReconstructor(ROBOT, M_PER_PX)
    q = np.random.default_rng(0).uniform(-0.4, 0.4, ROBOT.n_joints)
    _, jac = rec.marker_jacobian(q)
    eps = 1e-6
    numeric = np.stack([(marker_positions(q + eps * e) - marker_positions(q - eps * e)) / (2 * eps)
                        for e in np.eye(ROBOT.n_joints)], axis=-1)
    np.testing.assert_allclose(jac, numeric, atol=1e-8)
    # Marker m does not move with joints beyond its link.
    links = np.asarray(ROBOT.marker_links)
    for m, link in enumerate(links):
        assert np.all(jac[m, :, link:] == 0)


@pytest.mark.parametrize("hidden", [(), (3, 10, 16), (0, 8, 17)], ids=["all", "hidden_mid", "hidden_ends"])
def test_reconstruction_accuracy_from_noisy_markers(hidden):
    rng = np.random.default_rng(len(hidden) + hidden[0] if hidden else 7)
    rec = JointReconstructor(ROBOT, M_PER_PX)
    errors = []
    for _ in range(5):
        q_true = smooth_pose(rng)
        q_prev = np.clip(q_true + rng.normal(0, 0.02, q_true.shape), ROBOT.lower, ROBOT.upper)  # last frame
        xy = marker_positions(q_true) + rng.normal(0, 0.15 * M_PER_PX, (18, 2))
        valid = np.ones(18, bool)
        valid[list(hidden)] = False
        xy[~valid] = np.nan  # never read
        result = rec.solve(xy, valid, q_prev)
        assert np.all(result.q >= ROBOT.lower) and np.all(result.q <= ROBOT.upper)
        assert result.residual_px < 0.5
        assert np.isnan(result.marker_residual_px[~valid]).all()
        errors.append(link_rms_mm(result.q, q_true))
    limit = 1.0 if not hidden else 3.0
    assert max(errors) < limit, errors


def test_solution_stays_within_the_joint_limits():
    rec = JointReconstructor(ROBOT, M_PER_PX)
    q_true = np.full(ROBOT.n_joints, 0.5)
    # Markers of a pose bent beyond the limits: the fit must clip, not follow.
    beyond = np.full(ROBOT.n_joints, 0.7)
    result = rec.solve(marker_positions(beyond), np.ones(18, bool), q_true)
    assert np.all(result.q <= ROBOT.upper + 1e-12)
    assert np.any(np.isclose(result.q, ROBOT.upper))


def test_regularizers_decide_the_joints_without_evidence():
    rng = np.random.default_rng(3)
    q_true = smooth_pose(rng)
    q_prev = q_true + 0.05  # last frame: every joint 0.05 rad off
    valid = np.zeros(18, bool)
    valid[:9] = True  # only the proximal markers: the distal joints are not observed
    last_seen = ROBOT.marker_links[8]
    held = JointReconstructor(ROBOT, M_PER_PX, ReconstructorConfig(temporal_weight=3.0, smoothness_weight=0.0))
    result = held.solve(marker_positions(q_true), valid, q_prev)
    np.testing.assert_allclose(result.q[last_seen + 1:], q_prev[last_seen + 1:], atol=1e-6)
    assert result.residual_px < 0.5  # the observed part still fits
    smooth = JointReconstructor(ROBOT, M_PER_PX, ReconstructorConfig(temporal_weight=0.0, smoothness_weight=0.3))
    result = smooth.solve(marker_positions(q_true), valid, q_prev)
    # No temporal anchor: the unobserved joints continue the last observed bend.
    np.testing.assert_allclose(result.q[last_seen:], result.q[last_seen - 1], atol=0.01)


def test_bad_inputs_and_settings_are_refused():
    rec = JointReconstructor(ROBOT, M_PER_PX)
    with pytest.raises(ValueError, match=r"xy must be \[18, 2\]"):
        rec.solve(np.zeros((17, 2)), np.ones(17, bool), np.zeros(23))
    xy = marker_positions(np.zeros(23))
    xy[2] = np.nan
    with pytest.raises(ValueError, match="finite"):
        rec.solve(xy, np.ones(18, bool), np.zeros(23))
    with pytest.raises(ValueError, match="smoothness_weight must be >= 0 and finite, got -1"):
        ReconstructorConfig(smoothness_weight=-1.0)
    with pytest.raises(ValueError, match="m_per_px must be positive"):
        JointReconstructor(ROBOT, 0.0)
