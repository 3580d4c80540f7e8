"""The reference's substeps as one compiled call per batch (chain_kernel.c, O(n) per state).

The torch path of ``PhysicsReference.integrate`` costs about 100 small tensor ops and a batched
dense 23 x 23 Cholesky per substep, which is dispatch-bound at the predictor's batch sizes (K =
64: ~1.5 ms a transition). The C kernel does the same arithmetic in float64 without forming
the matrix (see its header); it equals the torch path to ~1e-12 rad (test_predictor_physics.py).

It is part of the compiled library of ``spirob_predictor.native`` (built once per machine).
Where that cannot be built, ``chain_kernel()`` returns None with the reason in
``kernel_error()``, and the reference keeps its torch path.
"""
from __future__ import annotations

import ctypes

import numpy as np

from .. import native

N_MAX = 64
_kernel: ctypes.CDLL | None = None


def chain_kernel() -> ctypes.CDLL | None:
    """The loaded kernel, compiling it on first use; None (and ``kernel_error()``) if that fails."""
    global _kernel
    if _kernel is None and (lib := native.library()) is not None:
        ptr = ctypes.POINTER(ctypes.c_double)
        lib.chain_integrate.restype = ctypes.c_int
        lib.chain_integrate.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_double, ptr, ptr, ptr, ptr]
        lib.chain_next.restype = ctypes.c_int
        lib.chain_next.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_double, ptr] + [ctypes.c_void_p] * 4
        _kernel = lib
    return _kernel


def kernel_error() -> str | None:
    return native.library_error()


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def integrate(consts: np.ndarray, substeps: int, h: float, q: np.ndarray, qd: np.ndarray, u: np.ndarray) -> None:
    """Advance q, qd [B, n] (C-contiguous float64, modified in place) under u [B, 2]."""
    lib = chain_kernel()
    if lib is None:
        raise RuntimeError(kernel_error())
    b, n = q.shape
    rc = lib.chain_integrate(b, n, int(substeps), float(h), _ptr(consts), _ptr(q), _ptr(qd), _ptr(u))
    if rc != 0:
        raise ValueError(f"chain kernel supports 1..{N_MAX} joints, got {n}")


def next_configuration(consts: np.ndarray, substeps: int, dt: float, q_t, q_prev, u, out) -> None:
    """``PhysicsReference.next_configuration`` on float32 torch tensors [B, n], [B, n], [B, 2]
    (C-contiguous, CPU) into ``out`` [B, n]: one call, no conversions."""
    lib = chain_kernel()
    if lib is None:
        raise RuntimeError(kernel_error())
    b, n = q_t.shape
    rc = lib.chain_next(b, n, int(substeps), float(dt), _ptr(consts), q_t.data_ptr(), q_prev.data_ptr(), u.data_ptr(),
                        out.data_ptr())
    if rc != 0:
        raise ValueError(f"chain kernel supports 1..{N_MAX} joints, got {n}")
