"""What predictor_node spends on one 64 x 300 ensemble outside the sampler, and on each command
plan it receives, the way it did before and the way it does now, side by side in one run.

    .venv/bin/python bench/bench_predictor_outputs.py [--repeats 20]

- markers: before, forward kinematics of every sample at every step (float64) and MarkerArray
  points built with keyword conversions (`Point(x=float(x), y=float(y), z=0.0)`); now,
  kinematics of only what the markers draw (16 tip paths, the mean bodies at 3 steps:
  `marker_specs`) and points from plain floats (`to_marker_array`);
- the ensemble message (`encode_ensemble`, unchanged, for scale);
- a 5-s command plan of 300 points: deserialize (rclpy) and `decode_command_plan`, before point
  by point, now as one array.
Best of --repeats, ms; the yardstick (bench/yardstick.py) is printed with the figures.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from geometry_msgs.msg import Point
from rclpy.serialization import deserialize_message, serialize_message
from trajectory_msgs.msg import JointTrajectory

from spirob_description import default_robot, forward_kinematics
from spirob_msgs_py import codecs
from spirob_msgs_py.codecs import encode_command_plan, encode_ensemble
from spirob_predictor.runtime.nodes.predictor_node import to_marker_array
from spirob_predictor.runtime.online import Prediction, marker_specs
from yardstick import machine_line


def best_ms(fn, repeats: int) -> float:
    fn()
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best * 1e3


def markers_before(prediction: Prediction) -> None:
    positions = forward_kinematics(prediction.angles.astype(np.float64), prediction.robot).astype(np.float32)
    k = positions.shape[0]
    for sample in np.linspace(0, k - 1, 16).round().astype(int):
        [Point(x=float(x), y=float(y), z=0.0) for x, y in positions[sample, :, -1].astype(np.float64)]
    for step in (59, 149, 299):
        body = positions[:, step].astype(np.float64).mean(0)
        [Point(x=float(x), y=float(y), z=0.0) for x, y in body]


def decode_plan_before(msg) -> np.ndarray:
    n = len(msg.joint_names)
    return np.stack([codecs._named_field(p.effort, n, None, f"command plan point {h} effort", required=True)
                     for h, p in enumerate(msg.points)])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args(argv)
    print(machine_line(), flush=True)
    rng = np.random.default_rng(0)
    robot = default_robot()
    angles = (0.1 * rng.standard_normal((64, 300, 23))).astype(np.float32)
    times = np.arange(1, 301) / 60.0
    prediction = Prediction(1.0, times, angles, None, robot)
    plan = serialize_message(encode_command_plan(1.0, np.arange(300) / 60.0, rng.uniform(0, 10, (300, 2))))
    message = deserialize_message(plan, JointTrajectory)
    rows = [
        ("markers, before (FK of all 64 x 300, keyword Points)", best_ms(lambda: markers_before(prediction), args.repeats)),
        ("markers, now: marker_specs", best_ms(lambda: marker_specs(prediction), args.repeats)),
        ("markers, now: to_marker_array", best_ms(lambda: to_marker_array(marker_specs(prediction), 1.0, "base"),
                                                  args.repeats)),
        ("ensemble message: encode_ensemble", best_ms(lambda: encode_ensemble(1.0, angles, times), args.repeats)),
        ("plan, 300 points: deserialize (rclpy)", best_ms(lambda: deserialize_message(plan, JointTrajectory),
                                                          args.repeats)),
        ("plan: decode before (point by point)", best_ms(lambda: decode_plan_before(message), args.repeats)),
        ("plan: decode_command_plan now", best_ms(lambda: codecs.decode_command_plan(message), args.repeats)),
    ]
    print("| step | ms |\n|---|---:|")
    for name, ms in rows:
        print(f"| {name} | {ms:.2f} |")
    print(machine_line())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
