"""Figures like the paper's Fig. 4 (one-step distributions) and Fig. 5 (recursive motion fans).

Positions are drawn in mm in the ``spirob_base`` frame (origin at joint 1); a body is the
polyline through the origin and its 23 link centres. Measured repeats are black/grey,
predictions coloured. Matplotlib Agg, PNG only.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from spirob_description import RobotDescription, forward_kinematics  # noqa: E402

MEASURED = "0.15"
PREDICTED = "tab:blue"
_MM = 1e3


def _bodies(ax, pos: np.ndarray, color, alpha: float, lw: float, label: str | None = None) -> None:
    """Draw bodies pos [S, J, 2] (m) as polylines from the base origin."""
    pos = np.asarray(pos) * _MM
    origin = np.zeros((pos.shape[0], 1, 2))
    lines = np.concatenate([origin, pos], 1)
    for i, line in enumerate(lines):
        ax.plot(line[:, 0], line[:, 1], color=color, alpha=alpha, lw=lw, label=label if i == 0 else None)


def _subsample(n: int, most: int, rng: np.random.Generator) -> np.ndarray:
    return np.sort(rng.choice(n, size=min(n, most), replace=False))


def plot_one_step(predicted_q: np.ndarray, measured_q: np.ndarray, current_q: np.ndarray,
                  query_time_s: np.ndarray, robot: RobotDescription, path: str | Path,
                  title: str, max_drawn: int = 64, seed: int = 0) -> Path:
    """Fig. 4: empirical vs predicted next-step distributions at each shown query time.

    predicted_q [K, N, Q, n], measured_q/current_q [N, Q, n] (Q = shown queries). Rows: the
    next-step bodies; the tip's next-step displacement from each repeat's own current tip;
    per-joint increments q_{t+1} - q_t (5-95 % band and median of the predictions pooled
    over repeats vs the measured increments).
    """
    rng = np.random.default_rng(seed)
    k, n_rep, n_q, n_j = predicted_q.shape
    fig, axes = plt.subplots(3, n_q, figsize=(4.2 * n_q, 10.5), squeeze=False)
    pred_pos = forward_kinematics(predicted_q, robot)  # [K, N, Q, J, 2]
    meas_pos = forward_kinematics(measured_q, robot)
    cur_pos = forward_kinematics(current_q, robot)
    for c in range(n_q):
        pooled = pred_pos[:, :, c].reshape(-1, n_j, 2)
        drawn = pooled[_subsample(len(pooled), max_drawn, rng)]
        ax = axes[0, c]
        _bodies(ax, drawn, PREDICTED, 0.25, 0.8, "predicted")
        _bodies(ax, meas_pos[:, c], MEASURED, 0.8, 0.8, "measured")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"t = {query_time_s[c]:.2f} s: next-step bodies")
        ax.set_xlabel("x (mm)")
        if c == 0:
            ax.set_ylabel("y (mm)")
            ax.legend(loc="best", fontsize=8)
        ax = axes[1, c]
        d_pred = (pred_pos[:, :, c, -1] - cur_pos[None, :, c, -1]).reshape(-1, 2) * _MM
        d_meas = (meas_pos[:, c, -1] - cur_pos[:, c, -1]) * _MM
        ax.scatter(d_pred[:, 0], d_pred[:, 1], s=4, color=PREDICTED, alpha=0.3, label="predicted")
        ax.scatter(d_meas[:, 0], d_meas[:, 1], s=30, marker="x", color="k", label="measured")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title("tip displacement over one step")
        ax.set_xlabel("dx (mm)")
        if c == 0:
            ax.set_ylabel("dy (mm)")
            ax.legend(loc="best", fontsize=8)
        ax = axes[2, c]
        inc_pred = np.degrees(predicted_q[:, :, c] - current_q[None, :, c]).reshape(-1, n_j)
        inc_meas = np.degrees(measured_q[:, c] - current_q[:, c])
        joints = np.arange(1, n_j + 1)
        lo, med, hi = np.quantile(inc_pred, [0.05, 0.5, 0.95], axis=0)
        ax.fill_between(joints, lo, hi, color=PREDICTED, alpha=0.3, label="predicted 5-95 %")
        ax.plot(joints, med, color=PREDICTED, lw=1.2, label="predicted median")
        for r in range(n_rep):
            ax.plot(joints, inc_meas[r], "k.", ms=3, label="measured" if r == 0 else None)
        ax.set_xlabel("joint")
        ax.set_title("joint increments")
        if c == 0:
            ax.set_ylabel("q(t+1) - q(t) (deg)")
            ax.legend(loc="best", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def draw_fan(ax, predicted: np.ndarray, measured: np.ndarray, t_s: np.ndarray | None = None,
             n_snapshots: int = 4, max_drawn: int = 32, seed: int = 0, legend: bool = True) -> None:
    """Bodies of predicted [K, H, J, 2] and measured [N, H, J, 2] (m) at evenly spaced steps
    (colour = time; t_s [H] labels them in seconds), with every measured tip path and a
    subsample of predicted tip paths."""
    rng = np.random.default_rng(seed)
    h = predicted.shape[1]
    steps = np.unique(np.linspace(0, h - 1, n_snapshots).round().astype(int))
    colors = plt.cm.viridis(np.linspace(0.0, 0.9, len(steps)))
    drawn = _subsample(predicted.shape[0], max_drawn, rng)
    for i in drawn:
        tip = predicted[i, :, -1] * _MM
        ax.plot(tip[:, 0], tip[:, 1], color=PREDICTED, alpha=0.15, lw=0.6)
    for n in range(measured.shape[0]):
        tip = measured[n, :, -1] * _MM
        ax.plot(tip[:, 0], tip[:, 1], color="k", alpha=0.6, lw=0.8, ls="--",
                label="measured tip paths" if n == 0 else None)
    for step, color in zip(steps, colors):
        _bodies(ax, predicted[drawn, step], color, 0.2, 0.8)
        _bodies(ax, measured[:, step], MEASURED, 0.9, 1.0)
        when = f"t = {t_s[step]:.1f} s" if t_s is not None else f"step {step + 1}"
        ax.plot([], [], color=color, lw=2, label=f"predicted, {when}")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    if legend:
        ax.legend(loc="best", fontsize=7)


def plot_rollout(predicted_q: np.ndarray, measured_q: np.ndarray, t_s: np.ndarray, q_hist: np.ndarray,
                 robot: RobotDescription, path: str | Path, title: str, n_snapshots: int = 6,
                 max_drawn: int = 32, seed: int = 0) -> Path:
    """Fig. 5: measured repeats vs the predicted fan of bodies over the horizon.

    Top: body snapshots at evenly spaced times (measured black, predicted blue, start body
    dashed). Bottom: tip x(t), tip y(t) (measured lines, predicted mean and 5-95 % band),
    the spread (RMS body distance to the mean) of predictions and measurements over time,
    and the planar tip paths.
    """
    rng = np.random.default_rng(seed)
    pred = forward_kinematics(predicted_q, robot)  # [K, H, J, 2]
    meas = forward_kinematics(measured_q, robot)
    start = forward_kinematics(q_hist[-1], robot)[None]
    h = pred.shape[1]
    steps = np.unique(np.linspace(0, h - 1, n_snapshots).round().astype(int))
    drawn = _subsample(pred.shape[0], max_drawn, rng)
    lims = np.concatenate([pred[drawn].reshape(-1, 2), meas.reshape(-1, 2), np.zeros((1, 2))]) * _MM
    lo, hi = lims.min(0) - 10, lims.max(0) + 10
    top = float(np.clip(3.0 * (hi[1] - lo[1]) / (hi[0] - lo[0]), 1.2, 4.0))  # snapshot row height (in)
    fig = plt.figure(figsize=(3.0 * len(steps), top + 4.6), layout="constrained")
    upper, lower = fig.subfigures(2, 1, height_ratios=[top + 0.4, 3.8])
    snapshot_axes = upper.subplots(1, len(steps), squeeze=False)[0]
    bottom_axes = lower.subplots(1, 4)
    for i, step in enumerate(steps):
        ax = snapshot_axes[i]
        _bodies(ax, start, "0.6", 0.8, 0.8)
        ax.lines[-1].set_linestyle(":")
        _bodies(ax, pred[drawn, step], PREDICTED, 0.2, 0.8, "predicted")
        _bodies(ax, meas[:, step], "k", 0.8, 0.9, "measured")
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_title(f"t = {t_s[step]:.2f} s", fontsize=9)
        ax.tick_params(labelsize=7)
        if i == 0:
            ax.legend(loc="best", fontsize=7)
    tip_p, tip_m = pred[:, :, -1] * _MM, meas[:, :, -1] * _MM
    for j, (coord, name) in enumerate([(0, "tip x (mm)"), (1, "tip y (mm)")]):
        ax = bottom_axes[j]
        q05, q95 = np.quantile(tip_p[..., coord], [0.05, 0.95], axis=0)
        ax.fill_between(t_s, q05, q95, color=PREDICTED, alpha=0.3, label="predicted 5-95 %")
        ax.plot(t_s, tip_p[..., coord].mean(0), color=PREDICTED, lw=1.2, label="predicted mean")
        for n in range(tip_m.shape[0]):
            ax.plot(t_s, tip_m[n, :, coord], color="k", lw=0.7, alpha=0.7, label="measured" if n == 0 else None)
        ax.set_xlabel("t (s)")
        ax.set_ylabel(name)
        if j == 0:
            ax.legend(loc="best", fontsize=7)
    ax = bottom_axes[2]
    for data, color, label in ((pred, PREDICTED, "predicted"), (meas, "k", "measured")):
        if data.shape[0] > 1:
            spread = np.sqrt(np.mean(np.sum((data - data.mean(0)) ** 2, -1), -1)) * _MM  # [S, H]
            ax.plot(t_s, spread.mean(0), color=color, label=f"{label} RMS spread")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("body distance to the mean (mm)")
    ax.legend(loc="best", fontsize=7)
    ax = bottom_axes[3]
    for i in drawn:
        ax.plot(tip_p[i, :, 0], tip_p[i, :, 1], color=PREDICTED, alpha=0.2, lw=0.6)
    for n in range(tip_m.shape[0]):
        ax.plot(tip_m[n, :, 0], tip_m[n, :, 1], color="k", lw=0.8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("tip x (mm)")
    ax.set_ylabel("tip y (mm)")
    ax.set_title("tip paths", fontsize=9)
    fig.suptitle(title)
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_fans_side_by_side(panels: Sequence[Sequence[tuple[str, np.ndarray, np.ndarray, np.ndarray] | None]],
                           row_labels: Sequence[str], column_labels: Sequence[str], path: str | Path,
                           title: str) -> Path:
    """A grid of 5-s fans: panels[row][col] = (label, predicted [K,H,J,2], measured [N,H,J,2], t [H]) or None."""
    n_rows, n_cols = len(panels), len(column_labels)
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(4.6 * n_cols, 4.4 * n_rows), squeeze=False)
    for r, row in enumerate(panels):
        for c in range(n_cols):
            ax = axes[r, c]
            entry = row[c] if c < len(row) else None
            if entry is None:
                ax.text(0.5, 0.5, "not evaluated", ha="center", va="center", transform=ax.transAxes)
                ax.set_axis_off()
            else:
                label, predicted, measured, t_s = entry
                draw_fan(ax, predicted, measured, t_s, legend=(r == 0 and c == 0))
                ax.set_title(label, fontsize=9)
            if c == 0:
                ax.annotate(row_labels[r], xy=(-0.32, 0.5), xycoords="axes fraction", rotation=90,
                            ha="center", va="center", fontsize=10)
            if r == 0:
                ax.annotate(column_labels[c], xy=(0.5, 1.12), xycoords="axes fraction", ha="center",
                            fontsize=11, weight="bold")
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
