"""`ros2 run spirob_predictor ensemble_monitor`: an example consumer of `prediction/ensemble`.

Decodes each ensemble (std_msgs/Float32MultiArray of joint angles) with
`spirob_msgs_py.codecs.decode_ensemble` into positions by forward kinematics (what any other node should
do) and logs the tip's 90 % region a few horizon times ahead: the radius around the sample
mean that holds 90 % of the samples, and the area of the Gaussian 90 % ellipse. A malformed
message is counted and reported in diagnostics, never a crash. Diagnostics: WARN while no
ensemble has arrived yet, STALE when the last one is older than `stale_after_s`, WARN after
a rejected one, OK otherwise. Parameters: MonitorConfig (report_times_s, level, link and
stale_after_s change live).
"""
from __future__ import annotations

from spirob_msgs_py.node_main import stop_early

stop_early(__name__, "ensemble_monitor")  # clean SIGINT/SIGTERM also while the imports below load

import math
import sys
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from std_msgs.msg import Float32MultiArray

from spirob_msgs_py import topics
from spirob_msgs_py.node_main import spin_node
from spirob_msgs_py.node_support import LIVE, NodeParameters, diagnostic_array, diagnostics_publisher, param
from spirob_msgs_py.codecs import CodecError, Ensemble, decode_ensemble
from spirob_msgs_py.qos import ensemble_qos


@dataclass(frozen=True)
class TipRegion:
    """Spread of one link's sampled positions at one horizon time (SI units)."""

    t_s: float  # time after the ensemble stamp of the step used
    mean_xy: np.ndarray  # [2] m
    radius_m: float  # `level` quantile of the distance to the mean
    ellipse_area_m2: float  # area of the Gaussian `level` ellipse (chi-square, 2 dof)


def tip_regions(ensemble: Ensemble, at_s: Sequence[float], level: float = 0.9, link: int = -1) -> list[TipRegion]:
    """Region of `link` (default: the tip) at the ensemble steps nearest to each time in `at_s`.

    Times beyond the horizon (more than half a step past its end) are left out."""
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    times = ensemble.times
    half_step = 0.5 * (times[1] - times[0]) if times.size > 1 else 0.0
    chi2 = -2.0 * np.log1p(-level)  # chi-square quantile with 2 degrees of freedom
    regions = []
    for t in at_s:
        if t > times[-1] + half_step:
            continue
        h = int(np.argmin(np.abs(times - t)))
        xy = ensemble.positions[:, h, link, :]  # [K, 2]
        mean = xy.mean(axis=0)
        radius = float(np.quantile(np.linalg.norm(xy - mean, axis=1), level))
        cov = np.cov(xy, rowvar=False) if xy.shape[0] > 1 else np.zeros((2, 2))
        area = float(np.pi * chi2 * np.sqrt(max(np.linalg.det(cov), 0.0)))
        regions.append(TipRegion(float(times[h]), mean, radius, area))
    return regions


@dataclass(frozen=True)
class MonitorConfig:
    """The monitor's parameters (config/ensemble_monitor.yaml)."""

    report_times_s: list = param([1.0, 3.0, 5.0], "horizon times to report (s)", when=LIVE)
    level: float = param(0.9, "probability mass of the region, in (0, 1)", range=(0.0, 1.0), when=LIVE)
    link: int = param(-1, "link index to follow (-1 = tip)", range=(-23, 22), when=LIVE)
    stale_after_s: float = param(5.0, "no ensemble for this long (wall s) is STALE", range=(0.1, 3600.0),
                                 when=LIVE)
    diagnostics_period_s: float = param(1.0, "diagnostics period (s)", range=(0.01, 3600.0))

    def __post_init__(self) -> None:
        if not 0 < self.level < 1:
            raise ValueError(f"level must be in (0, 1), got {self.level}")
        if not self.report_times_s or not all(math.isfinite(t) and t > 0 for t in self.report_times_s):
            raise ValueError(f"report_times_s must be finite times > 0, got {self.report_times_s}")


class EnsembleMonitor(Node):
    """Subscription -> decode -> tip_regions -> log line and diagnostics."""

    def __init__(self, **kwargs) -> None:
        super().__init__("ensemble_monitor", **kwargs)
        self.params = NodeParameters(self, MonitorConfig)
        self.received = 0
        self.rejected = 0
        self.last_error = ""
        self.last_summary = ""
        self.last_received: float | None = None  # monotonic time of the last valid ensemble
        self.started = time.monotonic()
        self.diag_pub = diagnostics_publisher(self)
        self.create_subscription(Float32MultiArray, topics.PREDICTION_ENSEMBLE, self.on_ensemble, ensemble_qos())
        self.create_timer(self.params.config.diagnostics_period_s, self.on_diagnostics)

    def on_ensemble(self, msg: Float32MultiArray) -> None:
        cfg = self.params.config
        try:
            ensemble = decode_ensemble(msg)
            regions = tip_regions(ensemble, cfg.report_times_s, cfg.level, cfg.link)
        except (CodecError, IndexError) as err:
            self.rejected += 1
            self.last_error = str(err)
            self.get_logger().warning(f"rejected an ensemble: {err}")
            return
        self.received += 1
        self.last_received = time.monotonic()
        k, h, n = ensemble.angles.shape
        parts = [f"t={r.t_s:.2f}s r{cfg.level * 100:.0f}={r.radius_m * 1e3:.1f}mm "
                 f"area={r.ellipse_area_m2 * 1e6:.0f}mm2" for r in regions]
        self.last_summary = "; ".join(parts)
        self.get_logger().info(f"ensemble @ {ensemble.stamp_s:.3f} s (K={k}, H={h}, n={n}): {self.last_summary}")

    def on_diagnostics(self) -> None:
        now, stale_after = time.monotonic(), self.params.config.stale_after_s
        age = None if self.last_received is None else now - self.last_received
        if age is None:
            level = DiagnosticStatus.WARN
            message = (f"no ensemble received on {self.resolve_topic_name(topics.PREDICTION_ENSEMBLE)} "
                       f"in {now - self.started:.1f} s")
        elif age > stale_after:
            level, message = DiagnosticStatus.STALE, f"no ensemble for {age:.1f} s (stale after {stale_after:g} s)"
        elif self.rejected:
            level, message = DiagnosticStatus.WARN, f"{self.rejected} rejected: {self.last_error}"
        else:
            level, message = DiagnosticStatus.OK, f"receiving ensembles ({self.received})"
        values = {"received": self.received, "rejected": self.rejected, "last": self.last_summary,
                  "last_age_s": "none" if age is None else f"{age:.3f}"}
        self.diag_pub.publish(diagnostic_array(self, "ensemble", level, message, values))


def main(args=None) -> int:
    return spin_node("ensemble_monitor", EnsembleMonitor, args)


if __name__ == "__main__":
    sys.exit(main())
