"""The Flow forecaster's inference rollout as one compiled call (flow_rollout.c).

``recursive_rollout`` in torch costs about 400 small tensor ops a transition, dispatch-bound at
the predictor's K = 64 rows. ``CompiledFlowRollout`` packs a TransitionModel's weights once
(transposed, padded to 8-float vectors) and runs all H transitions in C: physics step, GRU
history code (windowed, with each sample's input projection kept from when it entered the
window, or streamed), condition MLP, the ODE steps of the velocity field, projection. The
source draws are made here by torch, transition by transition, with the head's own
``source_noise``, so a generator gives the ensemble the torch path gives, to float32 rounding.

Inference only (no autograd): training keeps the torch path. ``supports(model)`` says which
models it runs (Flow heads, one GRU layer); the forecaster falls back to torch for the rest.
"""
from __future__ import annotations

import ctypes
import warnings
import weakref
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import torch
from torch import nn

from .. import native
from ..config import check_source_correlation, check_source_scale
from ..physics.reference import PhysicsReference
from .heads.base import correlate_in_time, source_noise
from .heads.flow import FlowHead
from .transition import TransitionModel

MAXL = 8
_F = ctypes.POINTER(ctypes.c_float)
_H = ctypes.POINTER(ctypes.c_ushort)


class _FlowNet(ctypes.Structure):
    """flow_rollout.c's FlowNet, field for field."""

    _fields_ = [(name, ctypes.c_int) for name in ("n", "L", "gh", "cond_linears")] + [
        ("cond_width", ctypes.c_int * (MAXL + 1))] + [
        (name, ctypes.c_int) for name in ("hh", "blocks", "steps", "midpoint", "stream", "use_physics", "substeps")] + [
        ("dt", ctypes.c_double), ("ln_eps", ctypes.c_double), ("phys", ctypes.POINTER(ctypes.c_double))] + [
        (name, _F) for name in ("q_mean", "q_std", "u_mean", "u_std", "d_mean", "d_std", "lower", "upper",
                                "gru_wqu", "gru_wd", "gru_bih", "gru_whh", "gru_bhh")] + [
        ("cond_w", _F * (MAXL + 1)), ("cond_b", _F * (MAXL + 1)), ("c_in", _F), ("c_in_b", _F), ("z_in_w", _F), ("z_in_b", _F)] + [
        (name, _F * MAXL) for name in ("blk_ln_w", "blk_ln_b", "blk_w", "blk_b")] + [
        (name, _F) for name in ("out_ln_w", "out_ln_b", "out_w", "out_b", "times")] + [
        ("part_seconds", ctypes.POINTER(ctypes.c_double)), ("bf16", ctypes.c_int),
        ("cond_w16", _H * (MAXL + 1)), ("c_in16", _H), ("blk_w16", _H * MAXL), ("gru_whh16", _H),
        ("from_reference", ctypes.c_int), ("r_mean", _F), ("r_std", _F)]
PARTS = ("physics reference", "history GRU", "condition encoder", "head ODE steps", "the rest")


def _pad8(x: int) -> int:
    return (x + 7) // 8 * 8


def _vector(t: torch.Tensor) -> np.ndarray:
    flat = t.detach().to(torch.float32).reshape(-1).numpy()
    out = np.zeros(_pad8(flat.size), np.float32)
    out[:flat.size] = flat
    return out


def _linear(weight: torch.Tensor, bias: torch.Tensor | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """A Linear as [in][pad8(out)] and its padded bias."""
    out_dim, in_dim = weight.shape
    w = np.zeros((in_dim, _pad8(out_dim)), np.float32)
    w[:, :out_dim] = weight.detach().to(torch.float32).T.numpy()
    return w, None if bias is None else _vector(bias)


def _bf16_pairs(w: np.ndarray) -> np.ndarray:
    """A packed [in][out] weight as bf16 (rounded to nearest even) pairs along the input,
    [ceil(in / 2)][out][2], an odd input's last pair padded with 0 (flow_rollout.c, FlowNet.bf16)."""
    rows = w.shape[0] + w.shape[0] % 2
    padded = np.zeros((rows, w.shape[1]), np.float32)
    padded[:w.shape[0]] = w
    bits = torch.from_numpy(padded).to(torch.bfloat16).view(torch.int16).numpy().view(np.uint16)
    return np.ascontiguousarray(bits.reshape(rows // 2, 2, w.shape[1]).transpose(0, 2, 1))


def _gates(matrix: torch.Tensor, hidden: int) -> np.ndarray:
    """A GRU weight [3h, in] (gates r, z, n) as [in][3 pad8(h)], each gate in its own padded block."""
    gp = _pad8(hidden)
    w = np.zeros((matrix.shape[1], 3 * gp), np.float32)
    for g in range(3):
        w[:, g * gp:g * gp + hidden] = matrix[g * hidden:(g + 1) * hidden].detach().to(torch.float32).T.numpy()
    return w


def _gate_bias(bias: torch.Tensor, hidden: int) -> np.ndarray:
    return _gates(bias[:, None], hidden)[0]


def bf16_supported() -> bool:
    """Whether the compiled library multiplies in bf16 on this host (built with AVX512-BF16)."""
    lib = native.library()
    return lib is not None and bool(lib.flow_rollout_bf16())


_warned_no_bf16 = False


def _warn_no_bf16() -> None:
    global _warned_no_bf16
    if not _warned_no_bf16:
        _warned_no_bf16 = True
        warnings.warn("bf16 sampling asked for, but this host's compiled kernels have no AVX512-BF16: "
                      "sampling in float32", RuntimeWarning, stacklevel=3)


def supports(model: TransitionModel) -> str | None:
    """None if the compiled rollout runs this model, else why not."""
    head = model.head
    if type(head) is not FlowHead:  # not isinstance: the diffusion head is a FlowHead with its own sampler
        return f"a {type(head).__name__}, not a Flow head"
    if model.history_encoder.gru.num_layers != 1:
        return "a GRU of more than one layer"
    linears = [m for m in model.condition_encoder.mlp if isinstance(m, nn.Linear)]
    if len(linears) > MAXL + 1 or len(head.blocks) > MAXL:
        return "more layers than the compiled rollout holds"
    if model.lower.numel() > 64:
        return "more than 64 joints"
    return None


class CompiledFlowRollout:
    """``rollout`` = ``recursive_rollout(model, physics, dt, ...)`` under inference mode, compiled.

    The weights are copied when this is built: ``compiled_rollout(model)`` rebuilds it after the
    model's parameters change."""

    def __init__(self, model: TransitionModel) -> None:
        reason = supports(model)
        if reason is not None:
            raise ValueError(f"the compiled rollout does not run this model: {reason}")
        lib = native.library()
        if lib is None:
            raise RuntimeError(native.library_error())
        self._fn = lib.flow_rollout
        self._fn.restype = ctypes.c_int
        self._fn.argtypes = [ctypes.POINTER(_FlowNet)] + [ctypes.c_int] * 3 + [ctypes.c_void_p] * 6
        self._bf16 = bf16_supported()
        self._model = weakref.ref(model)  # for the time features; the cache below is keyed on the model
        self._keep: list[np.ndarray] = []  # the packed arrays the struct points into
        self._net = self._pack(model)
        self._times_for: tuple | None = None

    def _ptr(self, a: np.ndarray | None):
        if a is None:
            return None
        a = np.ascontiguousarray(a, dtype=np.float32)
        self._keep.append(a)
        return a.ctypes.data_as(_F)

    def _ptr16(self, w: np.ndarray):
        """The bf16 copy of a packed weight (FlowNet.bf16), None where the host cannot use it."""
        if not self._bf16:
            return None
        a = _bf16_pairs(w)
        self._keep.append(a)
        return a.ctypes.data_as(_H)

    def _pack(self, model: TransitionModel) -> _FlowNet:
        net, norm, head = _FlowNet(), model.normalizer, model.head
        n, gru = model.lower.numel(), model.history_encoder.gru
        gh = gru.hidden_size
        net.n, net.L, net.gh = n, 0, gh
        net.stream, net.use_physics = int(model.streams_history), int(model.uses_physics)
        net.from_reference = int(model.from_reference)
        net.r_mean, net.r_std = self._ptr(_vector(norm.residual_mean)), self._ptr(_vector(norm.residual_std))
        for name in ("q_mean", "q_std", "u_mean", "u_std"):
            setattr(net, name, self._ptr(_vector(getattr(norm, name))))
        net.d_mean, net.d_std = self._ptr(_vector(norm.delta_mean)), self._ptr(_vector(norm.delta_std))
        net.lower, net.upper = self._ptr(_vector(model.lower)), self._ptr(_vector(model.upper))
        w_ih = _gates(gru.weight_ih_l0, gh)  # rows: q (n), first difference (n), u (2)
        net.gru_wqu = self._ptr(np.concatenate([w_ih[:n], w_ih[2 * n:]]))
        net.gru_wd = self._ptr(w_ih[n:2 * n])
        net.gru_bih = self._ptr(_gate_bias(gru.bias_ih_l0, gh))
        net.gru_whh = self._ptr(_gates(gru.weight_hh_l0, gh))
        net.gru_whh16 = self._ptr16(_gates(gru.weight_hh_l0, gh))
        net.gru_bhh = self._ptr(_gate_bias(gru.bias_hh_l0, gh))
        *hidden, output = [m for m in model.condition_encoder.mlp if isinstance(m, nn.Linear)]
        net.cond_linears = len(hidden)
        net.cond_width[0] = (hidden[0] if hidden else output).in_features
        for i, lin in enumerate(hidden):
            w, b = _linear(lin.weight, lin.bias)
            net.cond_width[i + 1] = lin.out_features
            net.cond_w[i], net.cond_b[i] = self._ptr(w), self._ptr(b)
            if i > 0:  # the first layer reads the condition's inputs (FlowNet.bf16): float32
                net.cond_w16[i] = self._ptr16(w)
        net.hh, net.blocks = head.z_in.out_features, len(head.blocks)
        # The MLP's output layer and the head's c_in are both linear, with nothing between them:
        # one product (in float64) saves a [cond_hidden x cond_dim] matmul a transition.
        c_in = head.c_in.weight.detach().double()
        bias = c_in @ output.bias.detach().double()
        if head.c_in.bias is not None:
            bias = bias + head.c_in.bias.detach().double()
        w, b = _linear(c_in @ output.weight.detach().double(), bias)
        net.c_in, net.c_in_b = self._ptr(w), self._ptr(b)
        # A per-rollout latent enters the condition as A w, so c_in's features as (c_in A) w [hh, d].
        self._latent_map = None if not model.latent_dim else (
            (c_in @ model.latent_in.weight.detach().double()).to(torch.float32))
        if hidden:
            net.c_in16 = self._ptr16(w)
        w, b = _linear(head.z_in.weight, head.z_in.bias)
        net.z_in_w, net.z_in_b = self._ptr(w), self._ptr(b)
        eps = {m.eps for m in head.modules() if isinstance(m, nn.LayerNorm)}
        net.ln_eps = eps.pop() if len(eps) == 1 else 1e-5
        for i, block in enumerate(head.blocks):
            w, b = _linear(block.linear.weight, block.linear.bias)
            net.blk_ln_w[i], net.blk_ln_b[i] = self._ptr(_vector(block.norm.weight)), self._ptr(_vector(block.norm.bias))
            net.blk_w[i], net.blk_b[i], net.blk_w16[i] = self._ptr(w), self._ptr(b), self._ptr16(w)
        net.out_ln_w, net.out_ln_b = self._ptr(_vector(head.out_norm.weight)), self._ptr(_vector(head.out_norm.bias))
        w, b = _linear(head.out.weight, head.out.bias)
        net.out_w, net.out_b = self._ptr(w), self._ptr(b)
        return net

    def _set_sampler(self, steps: int, solver: str) -> None:
        """The time features of every ODE evaluation, as FlowHead.integrate computes them."""
        if steps < 1 or solver not in ("euler", "midpoint"):
            raise ValueError(f"need steps >= 1 and solver euler|midpoint, got {steps}, {solver!r}")
        if self._times_for == (steps, solver):
            return
        head, h = self._model().head, 1.0 / steps
        grid = torch.arange(steps, dtype=torch.float32) * h
        with torch.inference_mode():
            times = head._time(grid if solver == "euler" else torch.cat([grid, grid + 0.5 * h]))
        packed = np.zeros((times.shape[0], _pad8(times.shape[1])), np.float32)
        packed[:, :times.shape[1]] = times.numpy()
        self._times = packed
        self._net.times = packed.ctypes.data_as(_F)
        self._net.steps, self._net.midpoint = steps, int(solver == "midpoint")
        self._times_for = (steps, solver)

    def rollout(self, physics: PhysicsReference, dt: float, q_hist: torch.Tensor, u_hist: torch.Tensor,
                u_future: torch.Tensor, n_samples: int, generator: torch.Generator | None = None, steps: int = 40,
                solver: str = "euler", truncate: bool = False, parts: np.ndarray | None = None,
                threads: int | None = None, bf16: bool = False, source_correlation: float = 0.0,
                latent: torch.Tensor | None = None, source_scale: float = 1.0) -> torch.Tensor:
        """q_hist [B, L, n], u_hist [B, L, 2], u_future [B, H, 2] -> [K, B, H, n], as recursive_rollout.
        ``parts``: float64 [5], seconds of each of PARTS added to it (the speed bench's breakdown;
        one thread). ``threads`` (default: torch's intra-op thread count): the K samples are split
        into that many blocks, each one C call on its own thread (ctypes releases the GIL); the
        trajectories are independent, so the result does not depend on it."""
        job = self.prepare(physics, dt, q_hist, u_hist, u_future, n_samples, generator, steps, solver, truncate,
                           parts, bf16, source_correlation, latent, source_scale)
        run_jobs([job], 1 if parts is not None else threads)
        return job.result()

    def prepare(self, physics: PhysicsReference, dt: float, q_hist: torch.Tensor, u_hist: torch.Tensor,
                u_future: torch.Tensor, n_samples: int, generator: torch.Generator | None = None, steps: int = 40,
                solver: str = "euler", truncate: bool = False, parts: np.ndarray | None = None,
                bf16: bool = False, source_correlation: float = 0.0,
                latent: torch.Tensor | None = None, source_scale: float = 1.0) -> "RolloutJob":
        """The rollout's inputs and source draws, ready to run in blocks of samples (``run_jobs``);
        ``bf16``: the hidden-layer matmuls in bf16 where the host has AVX512-BF16 (FlowNet.bf16),
        else float32 with a warning, once; ``source_correlation``: the draws made an AR(1)
        process over the transitions, as recursive_rollout makes them; ``latent``: a per-rollout
        latent model's w [K * B, d], else drawn from ``generator`` first, as recursive_rollout;
        ``source_scale``: the draws multiplied by it, as recursive_rollout."""
        if parts is not None and (parts.dtype != np.float64 or parts.shape != (len(PARTS),)):
            raise ValueError(f"parts must be float64 [{len(PARTS)}]")
        check_source_correlation(source_correlation, truncate)
        check_source_scale(source_scale)
        self._set_sampler(steps, solver)
        k, (b, length, n), horizon = n_samples, q_hist.shape, u_future.shape[1]
        rows = k * b  # row r = sample r // B of history r % B, as recursive_rollout
        row_bias = self._row_bias(rows, generator, latent)
        if not truncate and rows * n % 16 == 0:
            # One call: torch's CPU normal fills 16 values at a time, so for whole blocks of 16
            # this is the same stream as one draw per transition (tested), without 300 calls.
            noise = torch.randn(horizon, rows, n, generator=generator)
        else:
            noise = torch.empty(horizon, rows, n)
            for j in range(horizon):  # the torch path's draws, in its order
                noise[j] = source_noise((rows, n), generator, truncate, torch.float32)
        noise = correlate_in_time(noise, source_correlation)
        if source_scale != 1.0:
            noise.mul_(source_scale)
        net = _FlowNet.from_buffer_copy(self._net)  # its own copy: jobs of one model may run at once
        if bf16 and not self._bf16:
            _warn_no_bf16()
        net.bf16 = int(bool(bf16) and self._bf16)
        consts = physics._kernel_constants()
        net.L, net.substeps, net.dt = length, int(physics.substeps), float(dt)
        net.phys = consts.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        net.part_seconds = None if parts is None else parts.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        inputs = [x.detach().to(torch.float32).contiguous() for x in (q_hist, u_hist, u_future)]
        return RolloutJob(self._fn, net, (self, consts, self._times), k, b, horizon, noise, *inputs, row_bias)

    def _row_bias(self, rows: int, generator: torch.Generator | None, latent: torch.Tensor | None):
        """(c_in A) w per row [rows, pad8(hh)] for a per-rollout latent model, else None."""
        model = self._model()
        if self._latent_map is None:
            if latent is not None:
                raise ValueError("a latent was given to a model without one (model.rollout_latent_dim 0)")
            return None
        if latent is None:
            latent = model.draw_latent(rows, generator)
        if latent.shape != (rows, self._latent_map.shape[1]):
            raise ValueError(f"latent needs one row per rollout ({rows}), got {tuple(latent.shape)}")
        hh = self._latent_map.shape[0]
        out = torch.zeros(rows, _pad8(hh))
        out[:, :hh] = latent.detach().to(torch.float32) @ self._latent_map.T
        return out


class RolloutJob:
    """One prepared compiled rollout: ``run(lo, hi)`` computes units lo..hi-1, in any order and on
    any thread; ``result()`` is the [K, B, H, n] ensemble. The inputs are the B histories once
    (row r of a call starts from history r % B). A unit is a sample (its B rows) where K > 1, and
    a row where K = 1 (one sample per history, as ``rollout_each`` asks): a block of rows then
    reads its own histories, so such a job still shares the threads."""

    def __init__(self, fn, net: _FlowNet, keep: tuple, k: int, b: int, horizon: int, noise: torch.Tensor,
                 qh: torch.Tensor, uh: torch.Tensor, uf: torch.Tensor, row_bias: torch.Tensor | None = None) -> None:
        self._fn, self._net, self._keep, self.row_bias = fn, net, keep, row_bias
        self.k, self.b, self.horizon, self.noise, self.qh, self.uh, self.uf = k, b, horizon, noise, qh, uh, uf
        self.out = torch.empty(k * b, horizon, qh.shape[-1])

    @property
    def units(self) -> int:
        """What ``run`` counts: samples, or rows where each history has one sample."""
        return self.b if self.k == 1 else self.k

    def run(self, lo: int, hi: int) -> None:
        per_row = self.k == 1
        r0, r1 = (lo, hi) if per_row else (lo * self.b, hi * self.b)
        block = self.noise if (r0, r1) == (0, self.k * self.b) else self.noise[:, r0:r1].contiguous()
        bias = None if self.row_bias is None else self.row_bias[r0].data_ptr()
        h0 = r0 if per_row else 0  # the first history this block reads
        distinct = r1 - r0 if per_row else self.b
        rc = self._fn(ctypes.byref(self._net), r1 - r0, distinct, self.horizon, self.qh[h0].data_ptr(),
                      self.uh[h0].data_ptr(), self.uf[h0].data_ptr(), block.data_ptr(), bias,
                      self.out[r0].data_ptr())
        if rc != 0:
            raise RuntimeError(f"flow_rollout failed ({'unsupported sizes' if rc == -1 else 'out of memory'})")

    def result(self) -> torch.Tensor:
        return self.out.reshape(self.k, self.b, self.horizon, -1)


def run_jobs(jobs: list[RolloutJob], threads: int | None = None) -> None:
    """Runs the jobs' units (RolloutJob.units: samples, or rows) on ``threads`` threads (default:
    torch's count) in equal shares: the units of all jobs, laid end to end, are cut into that
    many contiguous ranges, so a seed ensemble of three members on two threads costs two calls a
    thread, not a member's samples split in halves or a third member waiting."""
    total = sum(job.units for job in jobs)
    threads = max(1, min(total, torch.get_num_threads() if threads is None else threads))
    cuts = [round(i * total / threads) for i in range(threads + 1)]
    shares: list[list[tuple[RolloutJob, int, int]]] = []
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        share, start = [], 0
        for job in jobs:
            a, b = max(lo, start), min(hi, start + job.units)
            if a < b:
                share.append((job, a - start, b - start))
            start += job.units
        shares.append(share)

    def work(share) -> None:
        for job, a, b in share:
            job.run(a, b)

    if threads == 1:
        work(shares[0])
    else:
        list(_pool(threads).map(work, shares))


_pools: dict[int, ThreadPoolExecutor] = {}


def _pool(threads: int) -> ThreadPoolExecutor:
    if threads not in _pools:
        _pools[threads] = ThreadPoolExecutor(threads, thread_name_prefix="flow_rollout")
    return _pools[threads]


_built: "weakref.WeakKeyDictionary[TransitionModel, tuple[list[nn.Module], tuple, CompiledFlowRollout]]" = \
    weakref.WeakKeyDictionary()


def _version(model: TransitionModel, submodules: list[nn.Module]) -> tuple:
    """Changes whenever a parameter or buffer of the model is replaced (identity) or modified in
    place (optimizer steps, load_state_dict: torch counts in-place writes in ``_version``). Read
    from each module's own tables: 5x cheaper than ``model.parameters()`` per call. The cache
    holds the submodules, never the model (its key, held weakly)."""
    return tuple((id(t), t._version) for module in (model, *submodules)
                 for table in (module._parameters, module._buffers) for t in table.values() if t is not None)


def compiled_rollout(model: TransitionModel) -> CompiledFlowRollout | None:
    """The compiled rollout of ``model`` at its current weights (built once per version), or None
    where ``supports`` refuses the model or the library cannot be built."""
    entry = _built.get(model)
    if entry is not None and entry[1] == _version(model, entry[0]):
        return entry[2]
    if supports(model) is not None or native.library() is None:
        return None
    submodules = [m for m in model.modules() if m is not model]
    entry = (submodules, _version(model, submodules), CompiledFlowRollout(model))
    _built[model] = entry
    return entry[2]
