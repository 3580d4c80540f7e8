"""The yardstick every bench prints beside its timings: this machine and its speed right now.

1-thread fp32 64x512x512 matmul GFLOP/s (best of a few) and the load average, so that figures
taken on the shared, noisy 2-core machine can be compared across runs and machines.
"""
from __future__ import annotations

import os
import platform
import time


def matmul_gflops(repeats: int = 20) -> float:
    """Best-of-`repeats` GFLOP/s of a [64, 512] x [512, 512] float32 matmul on one thread."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        a, b = torch.randn(64, 512), torch.randn(512, 512)
        best = float("inf")
        for _ in range(repeats):
            start = time.perf_counter()
            a @ b
            best = min(best, time.perf_counter() - start)
    finally:
        torch.set_num_threads(threads)
    return 2 * 64 * 512 * 512 / best / 1e9


def machine_line() -> str:
    """One line: CPU, cores, load average, yardstick."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    return (f"machine: {cpu}, {os.cpu_count()} cores, load average {load} (shared, noisy); "
            f"yardstick 1-thread fp32 64x512x512 matmul {matmul_gflops():.1f} GFLOP/s")


if __name__ == "__main__":
    print(machine_line())
