"""The yardstick every bench prints beside its timings: this machine and its speed right now.

1-thread fp32 64x512x512 matmul GFLOP/s (best of a few) and the load average, so that figures
taken on the shared, noisy 2-core machine can be compared across runs and machines.
"""
from __future__ import annotations

import os
import platform
import time


def matmul_gflops(dtype: "torch.dtype | None" = None, repeats: int = 200, rounds: int = 5) -> float:
    """One-thread GFLOP/s of a [64, 512] x [512, 512] matmul (float32 unless ``dtype``): the best of
    ``rounds`` rounds of ``repeats`` back-to-back calls (one call is too short to time alone)."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        dtype = dtype or torch.float32
        a, b = torch.randn(64, 512, dtype=dtype), torch.randn(512, 512, dtype=dtype)
        best = float("inf")
        for _ in range(rounds):
            start = time.perf_counter()
            for _ in range(repeats):
                a @ b
            best = min(best, (time.perf_counter() - start) / repeats)
    finally:
        torch.set_num_threads(threads)
    return 2 * 64 * 512 * 512 / best / 1e9


#: CPU features that decide the kernels' speed (the compiled kernels are built with -march=native):
#: sessions land on hosts of one model name with and without them.
VECTOR_FLAGS = ("avx2", "fma", "avx512f", "avx512_bf16", "amx_bf16")


def cpu() -> str:
    """The CPU's model name and which of VECTOR_FLAGS it has."""
    model, flags = platform.processor() or platform.machine(), set()
    try:
        info = open("/proc/cpuinfo").read().splitlines()
        model = next(line.split(":", 1)[1].strip() for line in info if line.startswith("model name"))
        flags = set(next(line.split(":", 1)[1].split() for line in info if line.startswith("flags")))
    except (OSError, StopIteration):
        pass
    return f"{model} ({' + '.join(f for f in VECTOR_FLAGS if f in flags) or 'vector features unknown'})"


def machine_line() -> str:
    """One line: CPU, cores, load average, yardstick."""
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    return (f"machine: {cpu()}, {os.cpu_count()} cores, load average {load} (shared, noisy); "
            f"yardstick 1-thread fp32 64x512x512 matmul {matmul_gflops():.1f} GFLOP/s")


if __name__ == "__main__":
    print(machine_line())
