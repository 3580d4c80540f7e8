"""ensemble_monitor: the tip region statistics, and the node decoding real ensembles over DDS
while surviving a malformed one."""
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from ros_helpers import NodeProcess, TestNode, status_values
from std_msgs.msg import Float32MultiArray

from spirob_msgs_py.codecs import Ensemble, encode_ensemble
from spirob_msgs_py.qos import ensemble_qos
from spirob_predictor.runtime.nodes.ensemble_monitor_node import tip_regions

DT = 1 / 60
K = 8000


def gaussian_ensemble(k, sigma_per_s, h=300, n=23, dt=DT, seed=0):
    """Tip spread grows linearly with time: sigma(t) = sigma_per_s * t, isotropic."""
    rng = np.random.default_rng(seed)
    times = (np.arange(h) + 1) * dt
    positions = np.zeros((k, h, n, 2))
    positions[:] = np.array([0.3, 0.1])
    positions[:, :, -1, :] += rng.normal(size=(k, h, 2)) * (sigma_per_s * times)[None, :, None]
    return positions, np.zeros((k, h, n)), times


def test_tip_regions_match_the_gaussian_90_percent_region():
    positions, angles, times = gaussian_ensemble(K, 0.01, h=50, n=3, dt=0.1)
    regions = tip_regions(Ensemble(positions, angles, times, 0.0), [1.0, 3.0, 5.0, 9.0])
    assert [round(r.t_s, 6) for r in regions] == [1.0, 3.0, 5.0]  # 9 s is past the horizon
    chi2 = -2 * np.log(0.1)
    for r in regions:
        sigma = 0.01 * r.t_s
        np.testing.assert_allclose(r.radius_m, sigma * np.sqrt(chi2), rtol=0.03)
        np.testing.assert_allclose(r.ellipse_area_m2, np.pi * chi2 * sigma**2, rtol=0.05)
        np.testing.assert_allclose(r.mean_xy, [0.3, 0.1], atol=5 * sigma / np.sqrt(K))


def test_monitor_node_reports_regions_and_survives_a_malformed_ensemble():
    """Angle ensembles (Float32MultiArray) decoded into positions by forward kinematics."""
    angles = np.random.default_rng(0).normal(scale=0.05, size=(16, 300, 23))
    times = (np.arange(300) + 1) * DT
    with TestNode() as test:
        pub = test.node.create_publisher(Float32MultiArray, "prediction/ensemble", ensemble_qos())
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", 50)

        def values():
            for array in reversed(diagnostics):
                for status in array.status:
                    if status.name.startswith("ensemble_monitor"):
                        return status_values(status)
            return {}

        with NodeProcess("ensemble_monitor", {"report_times_s": [1.0, 5.0]}) as node:
            test.spin_until(lambda: pub.get_subscription_count() >= 1, 10.0, "the monitor's subscription", node)
            pub.publish(encode_ensemble(12.5, angles, times))
            bad = encode_ensemble(12.6, angles, times)
            bad.data = bad.data[: len(bad.data) // 2]  # truncated payload
            pub.publish(bad)
            test.spin_until(lambda: values().get("received") == "1" and values().get("rejected") == "1", 10.0,
                            "diagnostics with one ensemble received and one rejected", node)
            assert node.running()
            assert node.stop() == 0
        out = node.output()
    assert "ensemble @ 12.500 s (K=16, H=300, n=23)" in out
    assert "t=1.00s r90=" in out and "t=5.00s r90=" in out
    assert "rejected an ensemble" in out


def test_monitor_node_is_warn_before_any_ensemble_ok_while_fresh_then_stale():
    angles = np.random.default_rng(1).normal(scale=0.05, size=(4, 60, 23))
    times = (np.arange(60) + 1) * DT
    with TestNode() as test:
        pub = test.node.create_publisher(Float32MultiArray, "prediction/ensemble", ensemble_qos())
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", 100)

        def newest():
            for array in reversed(diagnostics):
                for status in array.status:
                    if status.name.startswith("ensemble_monitor"):
                        return status
            return None

        params = {"stale_after_s": 0.6, "diagnostics_period_s": 0.1}
        with NodeProcess("ensemble_monitor", params) as node:
            test.spin_until(lambda: newest() is not None, 10.0, "the monitor's diagnostics", node)
            first = newest()
            assert first.level == DiagnosticStatus.WARN and first.message.startswith("no ensemble received on "
                                                                                     "/spirob/prediction/ensemble")
            assert first.hardware_id == "/spirob/ensemble_monitor"  # names the node, absolute /diagnostics
            test.spin_until(lambda: pub.get_subscription_count() >= 1, 10.0, "the monitor's subscription", node)
            pub.publish(encode_ensemble(3.0, angles, times))
            test.spin_until(lambda: newest().level == DiagnosticStatus.OK, 10.0, "OK after an ensemble", node)
            test.spin_until(lambda: newest().level == DiagnosticStatus.STALE, 10.0, "STALE without ensembles", node)
            assert newest().message.startswith("no ensemble for ")
            assert node.stop() == 0
