"""The paper's evaluation metrics (Table I, eq. 13-14) on body-position ensembles.

Inputs are link-centre positions in metres, ``predicted [K, H, J, 2]`` (K sampled futures of
one query) and ``measured [N, H, J, 2]`` (N measured repeats of the same query); every result
is in millimetres or percent. All arithmetic is float64 numpy and vectorised; the pairwise
distances of eq. 13 and of the spread ratio D are accumulated in chunks of samples so that
K = 64, H = 300, J = 23 stays within a few tens of MB.

``valid [N, H, J]`` (bool, optional) marks measured points that were actually observed (the
physical protocol uses valid marker observations only). With a mask:

- RMSE, ES and coverage of repeat n use repeat n's valid points (ES: both terms of eq. 13 on
  that support, so the score stays a proper scoring rule per repeat);
- the spread ratio D uses the common valid support across repeats (both numerator and
  denominator);
- the measured mean of Table I at (h, j) averages the repeats valid there.

Distance ``d`` is the RMS body-position distance over links and steps (eq. 14 with s_p = 1).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

#: Chi-square(2) 90 % quantile used by Table I for the ellipse coverage S90.
S90_THRESHOLD = 4.605
#: Covariance regularisation of S90 in simulation (Table I): (0.5 mm)^2 I_2.
DEFAULT_COV_REG_MM = 0.5
#: Bytes one chunk of pairwise squared distances may take.
_CHUNK_BYTES = 64 * 2**20
_MM = 1e3


@dataclass(frozen=True)
class ForecastMetrics:
    """Table I metrics of one query (or their average over queries); NaN where undefined."""

    shape_mm: float
    ee_mm: float
    es_mm: float
    spread_ratio: float
    m90_pct: float
    s90_pct: float

    def to_dict(self) -> dict[str, float | None]:
        """JSON-ready dict; undefined values (NaN) become None."""
        return {k: (None if not np.isfinite(v) else float(v)) for k, v in asdict(self).items()}

    @classmethod
    def mean(cls, items: list["ForecastMetrics"]) -> "ForecastMetrics":
        """Equal-weight average over queries or commands, ignoring undefined (NaN) entries."""
        if not items:
            raise ValueError("cannot average an empty list of metrics")
        rows = np.array([[getattr(m, k) for k in cls.__dataclass_fields__] for m in items], float)
        with np.errstate(invalid="ignore"):
            finite = np.isfinite(rows)
            sums = np.where(finite, rows, 0.0).sum(0)
            counts = finite.sum(0)
            values = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
        return cls(*map(float, values))


def _as_positions(name: str, x, min_samples: int) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 4 or x.shape[-1] != 2:
        raise ValueError(f"{name} must have shape [S, H, J, 2], got {x.shape}")
    if x.shape[0] < min_samples:
        raise ValueError(f"{name} needs at least {min_samples} samples, got {x.shape[0]}")
    if not np.all(np.isfinite(x)):
        bad = np.argwhere(~np.isfinite(x))[0]
        raise ValueError(f"{name} holds a non-finite value at index {tuple(int(i) for i in bad)}")
    return x


def _check(predicted, measured, valid, min_k: int = 2, min_n: int = 1):
    p = _as_positions("predicted", predicted, min_k)
    m = _as_positions("measured", measured, min_n)
    if p.shape[1:] != m.shape[1:]:
        raise ValueError(f"predicted {p.shape} and measured {m.shape} differ in [H, J, 2]")
    if valid is None:
        v = np.ones(m.shape[:3], dtype=bool)
    else:
        v = np.asarray(valid)
        if v.dtype != bool:
            raise ValueError(f"valid must be a bool mask, got dtype {v.dtype}")
        if v.shape != m.shape[:3]:
            raise ValueError(f"valid must have shape {m.shape[:3]} (measured [N, H, J]), got {v.shape}")
        empty = np.flatnonzero(~v.reshape(v.shape[0], -1).any(1))
        if empty.size:
            raise ValueError(f"measured repeat(s) {empty.tolist()} have no valid point")
    return p, m, v


def _pairwise_distance_sums(x: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """sum_{k != l} d_w(x_k, x_l) for every weight row w (weights [M, H*J], rows sum to 1).

    d_w(a, b) = sqrt(sum_{hj} w_hj ||a_hj - b_hj||^2). Chunked over k so the squared-distance
    block [chunk, K, H*J] stays under ``_CHUNK_BYTES``.
    """
    k = x.shape[0]
    xs, ys = _coordinates(x.reshape(k, -1, 2))
    chunk = max(1, _CHUNK_BYTES // (k * xs.shape[1] * 8 * 2))
    totals = np.zeros(weights.shape[0])
    for start in range(0, k, chunk):
        sq = _squared_distances(xs[start:start + chunk, None], ys[start:start + chunk, None], xs[None], ys[None])
        d = np.sqrt(np.maximum(sq @ weights.T, 0.0))  # [c, K, M]
        totals += d.sum((0, 1))  # diagonal terms are exactly 0
    return totals


def _coordinates(flat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x and y of points [..., P, 2] as two contiguous arrays [..., P]: the pairwise squared
    distances below run on contiguous memory (4x faster than on the interleaved pairs)."""
    return np.ascontiguousarray(flat[..., 0]), np.ascontiguousarray(flat[..., 1])


def _squared_distances(ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray) -> np.ndarray:
    """(ax - bx)^2 + (ay - by)^2, broadcast, in place on the temporaries."""
    dx, dy = ax - bx, ay - by
    dx *= dx
    dy *= dy
    dx += dy
    return dx


def _unique_rows(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of a bool mask [N, P] and each row's index among them (np.unique
    with axis=0 sorts the rows: 0.1 s for 8 x 6900, more than the score itself)."""
    first: dict[bytes, int] = {}
    inverse = np.array([first.setdefault(row.tobytes(), len(first)) for row in mask], dtype=np.int64)
    rows = np.empty((len(first), mask.shape[1]), dtype=bool)
    for key, i in first.items():
        rows[i] = np.frombuffer(key, dtype=bool)
    return rows, inverse


def _support_weights(mask: np.ndarray) -> np.ndarray:
    """Rows of uniform weights over each mask row's True entries (masks [M, H*J])."""
    m = mask.astype(np.float64)
    return m / m.sum(1, keepdims=True)


def rmse_mm(predicted, measured, valid=None, links: slice | int = slice(None),
            per_repeat: bool = False) -> float:
    """RMSE (mm) of the ensemble mean against the measured mean (Table I) over ``links``; NaN
    where no selected point was observed (ForecastMetrics.mean skips it).

    ``per_repeat=True`` instead takes each repeat's RMSE against the same ensemble mean and
    averages over repeats (the physical protocol: "RMSE measures the error of its mean ... averaged
    equally over repeats").
    """
    p, m, v = _check(predicted, measured, valid, min_k=1)
    sel = slice(links, links + 1 if links != -1 else None) if isinstance(links, int) else links
    mean_pred = p.mean(0)[:, sel]  # [H, j, 2]
    m, v = m[:, :, sel], v[:, :, sel]
    if per_repeat:  # a repeat that never saw the selected links (an occluded tip marker) is left out
        sq = np.sum((m - mean_pred[None]) ** 2, -1)  # [N, H, j]
        counts = v.sum((1, 2))
        seen = counts > 0
        if not seen.any():
            return float("nan")
        per = np.sqrt(np.where(v, sq, 0.0).sum((1, 2))[seen] / counts[seen])
        return float(per.mean() * _MM)
    counts = v.sum(0)  # [H, j]
    seen = counts > 0
    if not seen.any():
        return float("nan")
    mean_meas = np.where(v[..., None], m, 0.0).sum(0) / np.maximum(counts, 1)[..., None]
    sq = np.sum((mean_pred - mean_meas) ** 2, -1)
    return float(np.sqrt(sq[seen].mean()) * _MM)


def shape_rmse_mm(predicted, measured, valid=None, per_repeat: bool = False) -> float:
    """Shape RMSE (mm): all links (Table I)."""
    return rmse_mm(predicted, measured, valid, slice(None), per_repeat)


def ee_rmse_mm(predicted, measured, valid=None, per_repeat: bool = False) -> float:
    """End-effector RMSE (mm): the last moving-link centre (Table I)."""
    return rmse_mm(predicted, measured, valid, -1, per_repeat)


def energy_score_mm(predicted, measured, valid=None) -> float:
    """Fair Energy Score (eq. 13, mm) with d = RMS body distance, averaged over the N repeats.

    ES_n = 1/K sum_k d(P_k, P^n) - 1/(2K(K-1)) sum_{k != l} d(P_k, P_l), on repeat n's valid points.
    """
    p, m, v = _check(predicted, measured, valid)
    k, n = p.shape[0], m.shape[0]
    masks, inverse = _unique_rows(v.reshape(n, -1))
    weights = _support_weights(masks)  # [M, HJ]
    spread = _pairwise_distance_sums(p, weights) / (2.0 * k * (k - 1))  # [M]
    px, py = _coordinates(p.reshape(k, -1, 2))
    mx, my = _coordinates(m.reshape(n, -1, 2))
    scores = np.empty(n)
    for i in range(n):
        w = weights[inverse[i]]
        d = np.sqrt(_squared_distances(px, py, mx[i][None], my[i][None]) @ w)  # [K]
        scores[i] = d.mean() - spread[inverse[i]]
    return float(scores.mean() * _MM)


def spread_ratio(predicted, measured, valid=None) -> float:
    """D (Table I): mean pairwise predicted distance / mean pairwise measured distance.

    Both use the common valid support across repeats. NaN with fewer than two repeats or a
    zero measured spread (D is then undefined).
    """
    p, m, v = _check(predicted, measured, valid)
    k, n = p.shape[0], m.shape[0]
    if n < 2:
        return float("nan")
    common = v.all(0).reshape(1, -1)
    if not common.any():
        raise ValueError("the measured repeats have no common valid point: D is undefined")
    w = _support_weights(common)
    pred = _pairwise_distance_sums(p, w)[0] / (k * (k - 1))
    meas = _pairwise_distance_sums(m, w)[0] / (n * (n - 1))
    return float(pred / meas) if meas > 0 else float("nan")


def m90_pct(predicted, measured, valid=None) -> float:
    """M90 (%): measured coordinates inside the predicted 5-95 % per-coordinate interval."""
    p, m, v = _check(predicted, measured, valid)
    lo, hi = np.quantile(p, [0.05, 0.95], axis=0)  # [H, J, 2]
    inside = (m >= lo[None]) & (m <= hi[None])  # [N, H, J, 2]
    vv = np.broadcast_to(v[..., None], inside.shape)
    return float(100.0 * inside[vv].mean())


def mahalanobis_sq(predicted, measured, cov_reg_mm: float = DEFAULT_COV_REG_MM) -> np.ndarray:
    """e^T Sigma^-1 e per (n, h, j): e = p^n - mean(p_hat), Sigma = Cov(p_hat) (K-1) + reg^2 I."""
    p = _as_positions("predicted", predicted, 2)
    m = _as_positions("measured", measured, 1)
    if not (np.isfinite(cov_reg_mm) and cov_reg_mm >= 0):
        raise ValueError(f"cov_reg_mm must be finite and >= 0, got {cov_reg_mm}")
    mean = p.mean(0)
    c = p - mean
    reg = (cov_reg_mm / _MM) ** 2
    sxx = np.einsum("khj,khj->hj", c[..., 0], c[..., 0]) / (p.shape[0] - 1) + reg
    syy = np.einsum("khj,khj->hj", c[..., 1], c[..., 1]) / (p.shape[0] - 1) + reg
    sxy = np.einsum("khj,khj->hj", c[..., 0], c[..., 1]) / (p.shape[0] - 1)
    det = sxx * syy - sxy**2
    e = m - mean[None]
    ex, ey = e[..., 0], e[..., 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        d2 = (syy * ex**2 - 2.0 * sxy * ex * ey + sxx * ey**2) / det
    # A singular covariance (no spread and no regularisation) covers only an exact hit.
    return np.where(det > 0, d2, np.where((ex == 0) & (ey == 0), 0.0, np.inf))


def s90_pct(predicted, measured, valid=None, cov_reg_mm: float = DEFAULT_COV_REG_MM) -> float:
    """S90 (%): measured points inside the predicted Gaussian 90 % ellipse (Table I)."""
    _, _, v = _check(predicted, measured, valid)
    d2 = mahalanobis_sq(predicted, measured, cov_reg_mm)
    return float(100.0 * (d2[v] <= S90_THRESHOLD).mean())


def forecast_metrics(predicted, measured, valid=None, cov_reg_mm: float = DEFAULT_COV_REG_MM,
                     rmse_per_repeat: bool = False) -> ForecastMetrics:
    """All Table I metrics of one query: predicted [K, H, J, 2] vs measured [N, H, J, 2] (m)."""
    p, m, v = _check(predicted, measured, valid)
    mask = None if valid is None else v
    return ForecastMetrics(
        shape_mm=shape_rmse_mm(p, m, mask, rmse_per_repeat),
        ee_mm=ee_rmse_mm(p, m, mask, rmse_per_repeat),
        es_mm=energy_score_mm(p, m, mask),
        spread_ratio=spread_ratio(p, m, mask),
        m90_pct=m90_pct(p, m, mask),
        s90_pct=s90_pct(p, m, mask, cov_reg_mm),
    )
