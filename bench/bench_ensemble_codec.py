"""Time the prediction/ensemble PointCloud2 codec at the predictor's size (K=64, H=300, n=23).

Prints a table of median times per stage (encode, rclpy serialize, rclpy deserialize, decode)
for rclpy messages (the live path) and rosbags messages (the bag path).
Usage: .venv/bin/python bench/bench_ensemble_codec.py [--k 64 --horizon 300 --repeats 20]
"""
import argparse
import os
import time

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # no node is started, but be safe
os.environ.setdefault("ROS_DOMAIN_ID", "10")

import numpy as np  # noqa: E402

from spirob_msgs_py import codecs  # noqa: E402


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
    parser.add_argument("--links", type=int, default=23)
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    k, h, n = args.k, args.horizon, args.links
    positions = rng.normal(scale=0.1, size=(k, h, n, 2)).astype(np.float32)
    angles = rng.normal(scale=0.3, size=(k, h, n)).astype(np.float32)
    times = np.arange(1, h + 1) / 60.0

    rows = []
    for factory in (codecs.RCLPY, codecs.ROSBAGS):
        def encode():
            return codecs.encode_ensemble(1.0, positions, angles, times, factory=factory)
        msg = encode()
        data = factory.serialize(msg)  # first call loads the type support
        back = factory.deserialize(data, "sensor_msgs/msg/PointCloud2")
        decoded = codecs.decode_ensemble(back)
        assert np.array_equal(decoded.positions, positions) and np.array_equal(decoded.angles, angles)
        rows.append((factory.name, "encode_ensemble", median_ms(encode, args.repeats)))
        rows.append((factory.name, "serialize", median_ms(lambda: factory.serialize(msg), args.repeats)))
        rows.append((factory.name, "deserialize",
                     median_ms(lambda: factory.deserialize(data, "sensor_msgs/msg/PointCloud2"), args.repeats)))
        rows.append((factory.name, "decode_ensemble", median_ms(lambda: codecs.decode_ensemble(back), args.repeats)))

    points = k * h * n
    print(f"ensemble K={k} H={h} n={n}: {points} points, {points * 32 / 1e6:.1f} MB, "
          f"median of {args.repeats}")
    print(f"| {'messages':8} | {'stage':16} | {'ms':>8} |")
    print(f"|{'-' * 10}|{'-' * 18}|{'-' * 10}|")
    for source, stage, ms in rows:
        print(f"| {source:8} | {stage:16} | {ms:8.2f} |")


if __name__ == "__main__":
    main()
