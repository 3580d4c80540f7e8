"""The reference's substeps as one compiled call per batch (chain_kernel.c, O(n) per state).

The torch path of ``PhysicsReference.integrate`` costs about 100 small tensor ops and a batched
dense 23 x 23 Cholesky per substep, which is dispatch-bound at the predictor's batch sizes (K =
64: ~1.5 ms a transition). The C kernel does the same arithmetic in float64 without forming
the matrix (see its header); it equals the torch path to ~1e-12 rad (test_predictor_physics.py).

The kernel is compiled once per machine with the system C compiler into a per-user cache
(``$XDG_CACHE_HOME/spirob_predictor``, keyed by the source, the flags and the CPU) and loaded
with ctypes. Where no compiler is found, ``chain_kernel()`` warns once, returns None with the
reason in ``kernel_error()``, and the reference keeps its torch path.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).with_name("chain_kernel.c")
# No -ffast-math (it would let the compiler reorder the sums); -fno-math-errno lets sqrt vectorise.
FLAGS = ("-O3", "-march=native", "-mprefer-vector-width=512", "-fPIC", "-shared", "-fno-math-errno")
# Vector sin/cos from glibc's libmvec where it exists; else scalar calls.
VARIANTS = (("-DCHAIN_MVEC", "-lmvec", "-lm"), ("-lm",))
N_MAX = 64
_kernel: ctypes.CDLL | None = None
_error: str | None = None


def _cpu_tag() -> str:
    try:
        text = Path("/proc/cpuinfo").read_text()
        flags = next((line for line in text.splitlines() if line.startswith("flags")), "")
        model = next((line for line in text.splitlines() if line.startswith("model name")), "")
        return model + flags
    except OSError:
        return platform.processor()


def _cache_dir() -> Path:
    root = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(root) / "spirob_predictor"


def _compile(target: Path) -> None:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise RuntimeError("no C compiler (cc/gcc) on PATH")
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        out = Path(tmp) / target.name
        for extra in VARIANTS:
            proc = subprocess.run([cc, *FLAGS, str(SOURCE), "-o", str(out), *extra], capture_output=True, text=True)
            if proc.returncode == 0:
                os.replace(out, target)  # atomic: concurrent first uses see a whole library or none
                return
        raise RuntimeError(f"{cc} failed: {proc.stderr.strip()[:500]}")


def chain_kernel() -> ctypes.CDLL | None:
    """The loaded kernel, compiling it on first use; None (and ``kernel_error()``) if that fails."""
    global _kernel, _error
    if _kernel is not None or _error is not None:
        return _kernel
    key = hashlib.sha256(SOURCE.read_bytes() + repr((FLAGS, VARIANTS)).encode() + _cpu_tag().encode()).hexdigest()[:16]
    target = _cache_dir() / f"chain_kernel_{key}.so"
    try:
        if not target.is_file():
            _compile(target)
        lib = ctypes.CDLL(str(target))
        fn = lib.chain_integrate
        fn.restype = ctypes.c_int
        ptr = ctypes.POINTER(ctypes.c_double)
        fn.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_double, ptr, ptr, ptr, ptr]
        fn = lib.chain_next
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_double, ptr] + [ctypes.c_void_p] * 4
        _kernel = lib
    except (OSError, RuntimeError) as err:
        _error = f"physics chain kernel unavailable ({err}); using the torch reference path"
        warnings.warn(_error, RuntimeWarning, stacklevel=2)  # once: the fallback is ~20x slower
    return _kernel


def kernel_error() -> str | None:
    return _error


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def integrate(consts: np.ndarray, substeps: int, h: float, q: np.ndarray, qd: np.ndarray, u: np.ndarray) -> None:
    """Advance q, qd [B, n] (C-contiguous float64, modified in place) under u [B, 2]."""
    lib = chain_kernel()
    if lib is None:
        raise RuntimeError(_error)
    b, n = q.shape
    rc = lib.chain_integrate(b, n, int(substeps), float(h), _ptr(consts), _ptr(q), _ptr(qd), _ptr(u))
    if rc != 0:
        raise ValueError(f"chain kernel supports 1..{N_MAX} joints, got {n}")


def next_configuration(consts: np.ndarray, substeps: int, dt: float, q_t, q_prev, u, out) -> None:
    """``PhysicsReference.next_configuration`` on float32 torch tensors [B, n], [B, n], [B, 2]
    (C-contiguous, CPU) into ``out`` [B, n]: one call, no conversions."""
    lib = chain_kernel()
    if lib is None:
        raise RuntimeError(_error)
    b, n = q_t.shape
    rc = lib.chain_next(b, n, int(substeps), float(dt), _ptr(consts), q_t.data_ptr(), q_prev.data_ptr(), u.data_ptr(),
                        out.data_ptr())
    if rc != 0:
        raise ValueError(f"chain kernel supports 1..{N_MAX} joints, got {n}")
