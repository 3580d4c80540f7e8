"""spirob_description: geometry derived from the spiral, FK, tendons, profiles, robot.yaml."""
import math

import numpy as np
import pytest
import torch

from spirob_description import (NominalMechanics, RobotDescription, SpiralDesign, TendonRouting,
                                default_robot, forward_kinematics, get_profile, joint_positions,
                                marker_positions)
from spirob_description.profiles import PROFILES, HARDWARE_TEST, HARDWARE_TRAIN
from spirob_description.spiral import UnitShape, polygon_polar_moment

ROBOT = default_robot()
RNG = np.random.default_rng(0)


def test_published_geometry_is_reproduced():
    d = SpiralDesign()
    assert ROBOT.n_joints == 23
    assert d.beta == pytest.approx(1.0968, abs=1e-4)
    # Tip width ~10.0 mm, unit axial lengths ~46 mm (base) .. ~5.5 mm (tip), total ~464 mm.
    assert ROBOT.link_widths_m[-1, 1] * 1e3 == pytest.approx(10.0, abs=0.1)
    assert ROBOT.base_length_m * 1e3 == pytest.approx(46.0, abs=0.5)
    assert ROBOT.link_lengths_m[-1] * 1e3 == pytest.approx(5.5, abs=0.1)
    assert (ROBOT.total_length_m + ROBOT.base_length_m) * 1e3 == pytest.approx(464.0, abs=2.0)
    # Consecutive units are similar with ratio beta.
    np.testing.assert_allclose(ROBOT.link_lengths_m[:-1] / ROBOT.link_lengths_m[1:], d.beta, rtol=1e-12)
    np.testing.assert_allclose(ROBOT.link_masses_kg[:-1] / ROBOT.link_masses_kg[1:], d.beta**2, rtol=1e-9)
    np.testing.assert_allclose(ROBOT.joint_limits_rad, np.tile([-math.pi / 6, math.pi / 6], (23, 1)))


def test_trapezoid_inertia_matches_rectangle_formula():
    shape = UnitShape(length_m=0.04, proximal_width_m=0.02, distal_width_m=0.02)
    assert shape.centroid_x_m() == pytest.approx(0.02)
    # Rectangle: J = (L^3 w + w^3 L) / 12
    assert shape.polar_moment_m4() == pytest.approx((0.04**3 * 0.02 + 0.02**3 * 0.04) / 12, rel=1e-12)
    tri = np.array([[0, 0], [1, 0], [0, 1.0]])
    assert polygon_polar_moment(tri, (1 / 3, 1 / 3)) == pytest.approx(1 / 18, rel=1e-12)


def test_fk_straight_line_at_zero():
    p = forward_kinematics(np.zeros(23))
    np.testing.assert_allclose(p[:, 1], 0.0, atol=1e-15)
    starts = np.concatenate([[0.0], np.cumsum(ROBOT.link_lengths_m)[:-1]])
    np.testing.assert_allclose(p[:, 0], starts + ROBOT.link_center_offsets_m, atol=1e-15)
    tip = joint_positions(np.zeros(23))[-1]
    assert tip[0] == pytest.approx(ROBOT.total_length_m)


def test_equal_positive_angles_curl_toward_plus_y_and_mirror_symmetry():
    q = np.full(23, 0.2)
    p = forward_kinematics(q)
    assert np.all(p[1:, 1] > 0)
    np.testing.assert_allclose(forward_kinematics(-q), p * [1, -1], atol=1e-15)
    # The fully curled robot (every joint at the limit) closes into the log spiral: consecutive
    # joint-to-joint chords turn by exactly delta_theta.
    j = joint_positions(np.full(23, math.pi / 6))
    seg = np.diff(j, axis=0)
    ang = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
    np.testing.assert_allclose(np.diff(ang), math.pi / 6, atol=1e-12)


def test_fk_numpy_and_torch_agree_for_any_batch_shape():
    q = RNG.uniform(-0.5, 0.5, (4, 3, 23))
    p_np = forward_kinematics(q)
    p_t = forward_kinematics(torch.tensor(q))
    assert p_t.shape == (4, 3, 23, 2)
    np.testing.assert_allclose(p_t.numpy(), p_np, atol=1e-9)
    p32 = forward_kinematics(torch.tensor(q, dtype=torch.float32))
    np.testing.assert_allclose(p32.numpy(), p_np, atol=1e-6)
    qg = torch.tensor(q[0, 0], requires_grad=True)
    forward_kinematics(qg).sum().backward()
    assert torch.isfinite(qg.grad).all()


def test_fk_rejects_wrong_joint_count():
    with pytest.raises(ValueError, match="22 joints"):
        forward_kinematics(np.zeros(22))
    with pytest.raises(TypeError):
        forward_kinematics([0.0] * 23)


def test_markers_are_18_points_on_their_links():
    q = RNG.uniform(-0.4, 0.4, 23)
    m = marker_positions(q)
    assert m.shape == (18, 2)
    centres = forward_kinematics(q)[np.asarray(ROBOT.marker_links) - 1]
    np.testing.assert_allclose(m, centres, atol=1e-15)  # default: markers at the link centres


def test_tendon_jacobian_matches_finite_differences_and_published_arms():
    tr = TendonRouting(ROBOT)
    arms = -tr.jacobian(np.zeros(23))[0]
    assert arms[0] * 1e3 == pytest.approx(34.0, abs=0.5)
    assert arms[-1] * 1e3 == pytest.approx(4.5, abs=0.1)
    np.testing.assert_allclose(arms[:-1] / arms[1:], SpiralDesign().beta, rtol=1e-9)
    np.testing.assert_allclose(tr.jacobian(np.zeros(23))[1], -tr.jacobian(np.zeros(23))[0])
    for q in (RNG.uniform(-0.5, 0.5, 23), np.full(23, math.pi / 6)):
        jac = tr.jacobian(q)
        eps = 1e-7
        fd = np.stack([(tr.lengths(q + eps * e) - tr.lengths(q - eps * e)) / (2 * eps) for e in np.eye(23)], -1)
        np.testing.assert_allclose(jac, fd, atol=1e-8)
    qt = torch.tensor(RNG.uniform(-0.5, 0.5, (2, 23)))
    np.testing.assert_allclose(tr.jacobian(qt).numpy(), tr.jacobian(qt.numpy()), atol=1e-12)


def test_tendon_lengths_are_the_site_path_and_pulling_tendon_1_drives_positive_q():
    tr = TendonRouting(ROBOT)
    q = RNG.uniform(-0.5, 0.5, 23)
    # Rebuild the site path in the world frame from the site list and FK frames.
    joints = joint_positions(q)
    phi = np.concatenate([[0.0], np.cumsum(q)])
    for k in range(2):
        pts = []
        for body, local in tr.sites(k):
            origin = np.zeros(2) if body == 0 else joints[body - 1]
            c, s = math.cos(phi[body]), math.sin(phi[body])
            pts.append(origin + np.array([[c, -s], [s, c]]) @ local)
        path = np.sum(np.linalg.norm(np.diff(np.array(pts), axis=0), axis=1))
        assert tr.lengths(q)[k] == pytest.approx(path, abs=1e-12)
    tau = tr.joint_torques(np.zeros(23), np.array([10.0, 0.0]))
    assert np.all(tau > 0)
    assert np.all(tr.joint_torques(np.zeros(23), np.array([0.0, 10.0])) < 0)


def test_robot_yaml_round_trip_and_validation(tmp_path):
    path = tmp_path / "robot.yaml"
    ROBOT.save_yaml(path)
    back = RobotDescription.load_yaml(path)
    assert back.matches(ROBOT)
    np.testing.assert_allclose(back.link_inertias_kgm2, ROBOT.link_inertias_kgm2)
    for key in ("joint_names", "link_lengths_m", "link_center_offsets_m", "joint_limits_rad", "marker_links"):
        assert key in path.read_text()
    data = ROBOT.to_dict()
    data["link_lengths_m"] = data["link_lengths_m"][:-1]
    with pytest.raises(ValueError, match="link_lengths_m has shape"):
        RobotDescription.from_dict(data)
    data = ROBOT.to_dict()
    data["marker_links"] = [0] + data["marker_links"][1:]
    with pytest.raises(ValueError, match="marker_links"):
        RobotDescription.from_dict(data)
    with pytest.raises(FileNotFoundError):
        RobotDescription.load_yaml(tmp_path / "missing.yaml")


def test_profiles_are_pure_pull_only_functions_of_time():
    assert set(HARDWARE_TRAIN).isdisjoint(HARDWARE_TEST) and len(HARDWARE_TRAIN + HARDWARE_TEST) == 5
    t = np.linspace(0, 10, 601)
    seen = set()
    for name, prof in PROFILES.items():
        u = prof(t)
        assert u.shape == (601, 2) and np.all(u >= prof.floor_n)
        np.testing.assert_array_equal(u, prof(t))
        seen.add(u.tobytes())
    assert len(seen) == len(PROFILES)  # all distinct
    chirp, plain = get_profile("curl_chirp")(t), get_profile("curl")(t)
    assert np.abs(chirp - plain).max() > 0.5  # the chirp is there
    np.testing.assert_array_equal(chirp[t < 0.3], plain[t < 0.3])  # on the common procedure
    with pytest.raises(KeyError, match="unknown command profile"):
        get_profile("nope")
    with pytest.raises(ValueError):
        get_profile("curl")(np.array([np.nan]))


def test_mechanics_yaml_loads_and_tapers(tmp_path):
    m = NominalMechanics.load()
    k = m.joint_stiffness(ROBOT)
    np.testing.assert_allclose(k[:-1] / k[1:], SpiralDesign().beta**2, rtol=1e-9)
    assert m.coupling_stiffness(ROBOT).shape == (22,)
    bad = tmp_path / "m.yaml"
    bad.write_text("joint_stiffness_base_nm_per_rad: -1\n")
    with pytest.raises(ValueError, match="joint_stiffness_base_nm_per_rad"):
        NominalMechanics.load(bad)
    bad.write_text("stiffnes: 1\n")
    with pytest.raises(ValueError, match="unknown keys"):
        NominalMechanics.load(bad)
