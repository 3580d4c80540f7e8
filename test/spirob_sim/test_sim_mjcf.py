"""The generated MJCF is the description: link centres = FK(q), tendon lengths = routing, camera = calibration."""
import mujoco
import numpy as np
import pytest

from spirob_description import TendonRouting, default_robot, forward_kinematics, marker_positions
from spirob_sim.mjcf import MjcfOptions, build_mjcf
from spirob_sim.scenarios import NOMINAL
from spirob_sim.simulator import Simulator


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_string(build_mjcf())


def _set_q(model, data, q):
    robot = default_robot()
    for name, value in zip(robot.joint_names, q):
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_forward(model, data)


def test_link_centres_and_tendons_match_description(model):
    robot, routing = default_robot(), TendonRouting()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(7)
    bodies = [model.body(f"link_{i + 1}").id for i in range(robot.n_joints)]
    markers = [model.site(f"marker_{i}").id for i in robot.marker_links]
    for q in [np.zeros(robot.n_joints), np.full(robot.n_joints, robot.upper[0]),
              *rng.uniform(robot.lower, robot.upper, (5, robot.n_joints))]:
        _set_q(model, data, q)
        np.testing.assert_allclose(data.xipos[bodies, :2], forward_kinematics(q), atol=1e-9, rtol=0)
        np.testing.assert_allclose(data.site_xpos[markers, :2], marker_positions(q), atol=1e-9, rtol=0)
        np.testing.assert_allclose(data.ten_length[:2], routing.lengths(q), atol=1e-9, rtol=0)


def test_inertia_and_mechanics_come_from_description(model):
    robot = default_robot()
    bodies = [model.body(f"link_{i + 1}").id for i in range(robot.n_joints)]
    np.testing.assert_allclose(model.body_mass[bodies], robot.link_masses_kg, rtol=1e-12)
    np.testing.assert_allclose(model.body_inertia[bodies, 2], robot.link_inertias_kgm2, rtol=1e-12)
    for i, name in enumerate(robot.joint_names):
        np.testing.assert_allclose(model.jnt_range[model.joint(name).id], robot.joint_limits_rad[i])
    # Pull-only actuators: a tension can never push.
    assert np.all(model.actuator_ctrlrange[:, 0] == 0.0) and np.all(model.actuator_gear[:, 0] == -1.0)


def test_options_reject_unstable_limit():
    with pytest.raises(ValueError, match="timeconst"):
        MjcfOptions(timestep_s=0.002, limit_solref=(0.003, 1.0))


def test_render_shows_white_markers_where_the_calibration_puts_them():
    sim = Simulator(NOMINAL, 0)
    for _ in range(40):
        state = sim.step([3.0, 0.5])
    image = sim.render()
    sim.close()
    cam = sim.camera
    assert image.shape == (cam.height_px, cam.width_px, 3) and image.dtype == np.uint8
    uv = np.rint(cam.base_to_pixel(state.marker_xy_m)).astype(int)
    assert np.all(image[uv[:, 1], uv[:, 0]].min(axis=1) >= 240)  # white disc centres
    body_uv = np.rint(cam.base_to_pixel(state.link_centers_m[:3] + [0.0, 0.012])).astype(int)  # beside markers
    assert np.all(image[body_uv[:, 1], body_uv[:, 0]].max(axis=1) < 120)  # dark robot
    assert (image.max(axis=2) >= 240).mean() < 0.01 and image[-5, 5].max() < 60  # dark floor
