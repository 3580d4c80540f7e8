"""Camera pipeline accuracy and speed on a simulated run seen through the sim's camera.

Renders a command profile executed by spirob_sim's MuJoCo simulator at the camera rate
(20 Hz, 640x480, the description's calibration), runs spirob_hardware's CameraPipeline on
every frame (causally, as the camera node does) and compares with the simulator's truth:
marker error (mm), joint-angle error (deg), link-centre RMS error (mm) and processing time
per frame, once with all 18 markers and once with 3 hidden (painted over with the body's
grey, as an occluding cable would). Goals: link-centre RMS <= 1 mm, <= 10 ms per frame,
< 3 mm with 3 markers hidden. Falls back, with a note, to the OpenCV stand-in renderer
(spirob_hardware.camera.synthetic) on a scripted curl if spirob_sim cannot render.
Usage: .venv/bin/python bench/bench_camera.py [--profile hw_test_1 --duration 10 --hidden 4 10 15]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # no node is started, but be safe
os.environ.setdefault("ROS_DOMAIN_ID", "10")
os.environ.setdefault("MUJOCO_GL", "egl")

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from spirob_description import PROFILES, default_robot, forward_kinematics, get_profile, marker_positions  # noqa: E402
from spirob_description.camera import CameraCalibration  # noqa: E402
from spirob_hardware.camera import CameraPipeline  # noqa: E402
from spirob_hardware.camera.image import frame_to_gray  # noqa: E402
from spirob_hardware.camera.synthetic import SyntheticCamera  # noqa: E402


def sim_frames(profile: str, duration_s: float, rate_hz: float):
    """(t, gray, q_true) at the camera rate from the MuJoCo simulator."""
    from spirob_sim.simulator import Simulator

    sim = Simulator()
    sim.reset()
    stride = int(round(1.0 / (rate_hz * sim.dt)))
    command = get_profile(profile)
    n_steps = int(round(duration_s / sim.dt))
    tensions = command(np.arange(n_steps) * sim.dt)
    frames = []
    for k in tqdm(range(n_steps), desc=f"simulating {profile}", leave=False):
        if k % stride == 0:
            frames.append((sim.time, frame_to_gray(np.ascontiguousarray(sim.render()[..., ::-1])), sim.state.q.copy()))
        sim.step(tensions[k])
    sim.close()
    return frames


def synthetic_frames(duration_s: float, rate_hz: float):
    """(t, gray, q_true) of a scripted curl-and-uncurl drawn by the OpenCV stand-in."""
    camera = SyntheticCamera()
    rng = np.random.default_rng(0)
    shape = np.linspace(0.25, 1.0, default_robot().n_joints)
    frames = []
    for t in np.arange(0.0, duration_s, 1.0 / rate_hz):
        q = 0.5 * np.sin(2 * np.pi * t / duration_s) * shape
        frames.append((float(t), camera.render(q, rng=rng), q))
    return frames


def occlude(gray: np.ndarray, uv: np.ndarray, radius_px: float) -> np.ndarray:
    """Paint each marker at uv [k, 2] with the median grey of a ring around it (a covering cable)."""
    out = gray.copy()
    for u, v in uv:
        ring = np.zeros_like(gray)
        cv2.circle(ring, (int(round(u)), int(round(v))), int(np.ceil(radius_px * 3)), 1, 2)
        level = int(np.median(gray[ring > 0]))
        cv2.circle(out, (int(round(u)), int(round(v))), int(np.ceil(radius_px + 1.5)), level, -1)
    return out


def evaluate(frames, hidden: tuple[int, ...], calibration: CameraCalibration) -> dict:
    robot = default_robot()
    pipeline = CameraPipeline(calibration, robot)
    radius_px = calibration.marker_radius_m / calibration.m_per_px
    marker_err, angle_err, link_sq, link_rms, times, cpu, swaps, lost = [], [], [], [], [], [], 0, 0
    for t, gray, q_true in tqdm(frames, desc=f"tracking, hidden {list(hidden)}", leave=False):
        true_xy = marker_positions(q_true, robot)
        if hidden:
            gray = occlude(gray, calibration.base_to_pixel(true_xy[list(hidden)]), radius_px)
        cpu_start = time.process_time()
        frame = pipeline.process(gray, t)
        cpu.append(time.process_time() - cpu_start)
        times.append(frame.processing_s)
        if not frame.ok:
            lost += 1
            continue
        err = np.linalg.norm(frame.marker_xy[frame.valid] - true_xy[frame.valid], axis=-1)
        swaps += int((err > 3 * calibration.m_per_px).sum())
        marker_err.append(err)
        angle_err.append(frame.q - q_true)
        sq = np.sum((forward_kinematics(frame.q, robot) - forward_kinematics(q_true, robot)) ** 2, axis=-1)
        link_sq.append(sq)
        link_rms.append(np.sqrt(sq.mean()))
    marker_err = np.concatenate(marker_err) * 1e3 if marker_err else np.full(1, np.nan)
    angle_err = np.degrees(np.stack(angle_err)) if angle_err else np.full((1, 1), np.nan)
    link_rms = np.array(link_rms) * 1e3 if link_rms else np.full(1, np.nan)
    times = np.array(times) * 1e3
    return {
        "frames": len(frames), "lost": lost, "wrong_id": swaps,
        "marker_mean_mm": float(marker_err.mean()), "marker_p95_mm": float(np.percentile(marker_err, 95)),
        "angle_rms_deg": float(np.sqrt(np.mean(angle_err ** 2))), "angle_max_deg": float(np.abs(angle_err).max()),
        "link_rms_mm": float(np.sqrt(np.mean(np.concatenate(link_sq)))) * 1e3 if link_sq else float("nan"),
        "link_rms_worst_frame_mm": float(link_rms.max()),
        "ms_mean": float(times.mean()), "ms_p95": float(np.percentile(times, 95)), "ms_max": float(times.max()),
        "cpu_ms_mean": float(np.mean(cpu)) * 1e3,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", default="hw_test_1", choices=sorted(PROFILES))
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
    parser.add_argument("--hidden", type=int, nargs=3, default=[4, 10, 15], metavar="M",
                        help="the three markers (0-based) hidden in the second run")
    parser.add_argument("--renderer", choices=("sim", "synthetic"), default="sim")
    args = parser.parse_args()
    n_markers = len(default_robot().marker_links)
    if not args.duration > 0 or any(not 0 <= m < n_markers for m in args.hidden) or len(set(args.hidden)) != 3:
        parser.error(f"--duration must be > 0 and --hidden three distinct markers in 0..{n_markers - 1}")
    calibration = CameraCalibration.load()
    renderer = args.renderer
    if renderer == "sim":
        try:
            from spirob_sim.simulator import Simulator

            if not hasattr(Simulator, "render"):
                raise ImportError("spirob_sim.simulator.Simulator has no render()")
        except ImportError as exc:
            print(f"note: spirob_sim cannot render ({exc}); using the OpenCV stand-in renderer")
            renderer = "synthetic"
    start = time.perf_counter()
    frames = (sim_frames(args.profile, args.duration, calibration.rate_hz) if renderer == "sim"
              else synthetic_frames(args.duration, calibration.rate_hz))
    render_s = time.perf_counter() - start
    source = f"MuJoCo sim, profile {args.profile}" if renderer == "sim" else "OpenCV stand-in, scripted curl"
    print(f"camera pipeline on {len(frames)} frames ({source}, {calibration.width_px}x{calibration.height_px}, "
          f"{calibration.mm_per_px} mm/px, {calibration.rate_hz:g} Hz; rendering took {render_s:.1f} s)")
    load = os.getloadavg()[0]
    print(f"load average {load:.2f} on {os.cpu_count()} cores (wall times include waiting for the CPU)")
    rows = [("all 18 markers", evaluate(frames, (), calibration)),
            ("3 hidden " + ",".join(map(str, args.hidden)), evaluate(frames, tuple(args.hidden), calibration))]
    header = (f"{'case':<24} {'lost':>5} {'wrongID':>7} {'marker mm':>16} {'joint deg':>15} "
              f"{'link RMS mm':>17} {'ms/frame (wall)':>20} {'cpu ms':>7}")
    print(header)
    print(f"{'':<24} {'':>5} {'':>7} {'mean / p95':>16} {'rms / max':>15} {'all / worst frame':>17} "
          f"{'mean / p95 / max':>20} {'mean':>7}")
    for name, r in rows:
        print(f"{name:<24} {r['lost']:>5} {r['wrong_id']:>7} {r['marker_mean_mm']:>7.3f} / {r['marker_p95_mm']:<6.3f} "
              f"{r['angle_rms_deg']:>6.2f} / {r['angle_max_deg']:<6.2f} {r['link_rms_mm']:>7.3f} / "
              f"{r['link_rms_worst_frame_mm']:<7.3f} {r['ms_mean']:>5.2f} / {r['ms_p95']:>5.2f} / {r['ms_max']:<6.2f} "
              f"{r['cpu_ms_mean']:>7.2f}")
    full, hidden = rows[0][1], rows[1][1]
    goals = [("link-centre RMS <= 1 mm (all markers)", full["link_rms_mm"] <= 1.0),
             ("<= 10 ms per frame (mean, all markers)", full["ms_mean"] <= 10.0),
             ("link-centre RMS < 3 mm (3 hidden)", hidden["link_rms_mm"] < 3.0)]
    for goal, met in goals:
        print(f"  {'met ' if met else 'MISSED'}  {goal}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
