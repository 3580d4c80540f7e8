"""The camera pipeline on frames rendered by spirob_sim's MuJoCo camera (the real renderer the
sim node publishes): joint angles of a simulated curl reconstructed within the goals."""
import numpy as np
from spirob_description import forward_kinematics, get_profile, marker_positions
from spirob_hardware.camera import CameraPipeline
from spirob_hardware.camera.image import image_to_gray
from spirob_sim import simulator


def test_pipeline_tracks_a_rendered_simulated_curl():
    with simulator.Simulator() as sim:
        sim.reset()
        stride = int(round(1.0 / (sim.camera.rate_hz * sim.dt)))
        tensions = get_profile("curl")(np.arange(40 * stride) * sim.dt)
        pipeline = CameraPipeline(sim.camera, sim.robot)
        errors, moved = [], 0.0
        for k, tension in enumerate(tensions):
            if k % stride == 0:
                rgb = sim.render()
                gray = image_to_gray(rgb.tobytes(), rgb.shape[1], rgb.shape[0], "rgb8", rgb.shape[1] * 3)
                frame = pipeline.process(gray, sim.time)
                state = sim.state
                assert frame.ok and frame.n_valid == 18, frame.status
                marker_err = np.linalg.norm(frame.marker_xy - marker_positions(state.q, sim.robot), axis=-1)
                assert marker_err.max() < 1.0e-3  # right identities, sub-millimetre centroids
                link_err = forward_kinematics(frame.q, sim.robot) - state.link_centers_m
                errors.append(np.sqrt(np.mean(np.sum(link_err ** 2, -1))))
                moved = max(moved, float(np.abs(state.q).max()))
            sim.step(tension)
    assert moved > 0.2  # the robot really curled
    assert np.sqrt(np.mean(np.square(errors))) < 1.0e-3
