"""Size and speed of the prediction/ensemble codecs at the predictor's size (K=64, H=300, n=23):
the Float32MultiArray of joint angles (the topic, new) beside the PointCloud2 view (the topic's
old type, now the optional `prediction/ensemble_cloud`), in one run.

Prints the serialized size of each and a table of median times per stage (encode, serialize,
deserialize, decode; decode of the array includes forward kinematics to positions) for rclpy
messages (the live path) and rosbags messages (the bag path), with the machine's yardstick.
Usage: .venv/bin/python bench/bench_ensemble_codec.py [--k 64 --horizon 300 --repeats 20]
"""
import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # no node is started, but be safe
os.environ.setdefault("ROS_DOMAIN_ID", "10")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402

from spirob_description import default_robot, forward_kinematics  # noqa: E402
from spirob_msgs_py import codecs, topics  # noqa: E402
from yardstick import machine_line  # noqa: E402


def median_ms(fn, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--k", type=int, default=64)
    parser.add_argument("--horizon", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    robot = default_robot()
    k, h, n = args.k, args.horizon, robot.n_joints
    angles = rng.uniform(robot.lower, robot.upper, size=(k, h, n)).astype(np.float32)
    positions = forward_kinematics(angles.astype(np.float64), robot).astype(np.float32)
    times = np.arange(1, h + 1) / 60.0
    print(machine_line())
    formats = {"array": (topics.FLOAT32_MULTI_ARRAY_TYPE,
                         lambda f: codecs.encode_ensemble(1.0, angles, times, factory=f)),
               "cloud": (topics.POINT_CLOUD2_TYPE,
                         lambda f: codecs.encode_ensemble_cloud(1.0, positions, angles, times, factory=f))}
    rows, sizes = [], {}
    for factory in (codecs.RCLPY, codecs.ROSBAGS):
        for fmt, (type_name, encode) in formats.items():
            msg = encode(factory)
            data = factory.serialize(msg)  # first call loads the type support
            sizes[fmt] = len(data)
            back = factory.deserialize(data, type_name)
            decoded = codecs.decode_ensemble(back)
            assert np.array_equal(decoded.angles, angles)
            assert np.abs(decoded.positions - forward_kinematics(angles.astype(np.float64))).max() < 1e-6
            rows.append((factory.name, fmt, "encode", median_ms(lambda: encode(factory), args.repeats)))
            rows.append((factory.name, fmt, "serialize", median_ms(lambda: factory.serialize(msg), args.repeats)))
            rows.append((factory.name, fmt, "deserialize",
                         median_ms(lambda: factory.deserialize(data, type_name), args.repeats)))
            rows.append((factory.name, fmt, "decode", median_ms(lambda: codecs.decode_ensemble(back), args.repeats)))
    print(f"ensemble K={k} H={h} n={n}, median of {args.repeats}: serialized "
          f"array (Float32MultiArray of angles) {sizes['array'] / 1e6:.2f} MB, "
          f"cloud (PointCloud2, 32 B a point) {sizes['cloud'] / 1e6:.2f} MB")
    print(f"| {'messages':8} | {'format':6} | {'stage':12} | {'ms':>8} |")
    print(f"|{'-' * 10}|{'-' * 8}|{'-' * 14}|{'-' * 10}|")
    for source, fmt, stage, ms in rows:
        print(f"| {source:8} | {fmt:6} | {stage:12} | {ms:8.2f} |")


if __name__ == "__main__":
    main()
