"""The compiled kernels, as one shared library built on first use (physics/chain_kernel.c: the
physics reference's substeps; models/flow_rollout.c: the Flow forecaster's rollout, which calls
the physics step directly).

The library is compiled once per machine with the system C compiler into a per-user cache
(``$XDG_CACHE_HOME/spirob_predictor``, keyed by the sources, the flags and the CPU) and loaded
with ctypes. Where no compiler is found, ``library()`` warns once, returns None with the reason in
``library_error()``, and every caller keeps its torch path (the same results, slower).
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

PACKAGE = Path(__file__).resolve().parent
SOURCES = (PACKAGE / "physics" / "chain_kernel.c", PACKAGE / "models" / "flow_rollout.c")
# No -ffast-math (it would let the compiler reorder the sums); -fno-math-errno lets sqrt vectorise.
FLAGS = ("-O3", "-march=native", "-mprefer-vector-width=512", "-fPIC", "-shared", "-fno-math-errno")
# Vector sin/cos from glibc's libmvec where it exists; else scalar calls.
VARIANTS = (("-DCHAIN_MVEC", "-lmvec", "-lm"), ("-lm",))
_library: ctypes.CDLL | None = None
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
            proc = subprocess.run([cc, *FLAGS, *map(str, SOURCES), "-o", str(out), *extra], capture_output=True,
                                  text=True)
            if proc.returncode == 0:
                os.replace(out, target)  # atomic: concurrent first uses see a whole library or none
                return
        raise RuntimeError(f"{cc} failed: {proc.stderr.strip()[:500]}")


def library() -> ctypes.CDLL | None:
    """The loaded library, compiling it on first use; None (and ``library_error()``) if that fails."""
    global _library, _error
    if _library is not None or _error is not None:
        return _library
    digest = hashlib.sha256(repr((FLAGS, VARIANTS)).encode() + _cpu_tag().encode())
    for source in SOURCES:
        digest.update(source.read_bytes())
    target = _cache_dir() / f"spirob_kernels_{digest.hexdigest()[:16]}.so"
    try:
        if not target.is_file():
            _compile(target)
        _library = ctypes.CDLL(str(target))
    except (OSError, RuntimeError) as err:
        _error = f"compiled kernels unavailable ({err}); using the torch paths"
        warnings.warn(_error, RuntimeWarning, stacklevel=2)  # once: the fallbacks are 3-20x slower
    return _library


def library_error() -> str | None:
    return _error
