"""Test-wide isolation: every test process keeps DDS on loopback and in a domain of its own."""
import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("MUJOCO_GL", "egl")
# One DDS domain per pytest-xdist worker (gw0 -> 60, gw1 -> 61, ...) so tests cannot cross-talk.
_worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
# SPIROB_TEST_DOMAIN_BASE lets several suites run side by side on one machine.
_base = int(os.environ.get("SPIROB_TEST_DOMAIN_BASE", "60"))
os.environ["ROS_DOMAIN_ID"] = str(_base + int(_worker.removeprefix("gw") or 0))

_ROS_USES = ("import rclpy", "from rclpy", "ros_helpers", "spirob_predictor.apps.bringup", "from spirob_predictor.apps import bringup")


def pytest_collection_modifyitems(config, items):
    """Mark every test of a module that starts ROS as `ros`, so `make test-fast` (-m "not slow
    and not ros") is the maintainer's quick loop without a marker to forget per file. A `ros`
    test may run once more after a failure (pytest-rerunfailures; the report shows it as R):
    node start-up and DDS discovery times on a loaded 2-core machine still make a few of them
    miss a deadline now and then, and a real defect fails both runs."""
    import pytest

    ros_modules: dict[str, bool] = {}
    for item in items:
        path = str(item.fspath)
        if path not in ros_modules:
            try:
                text = open(path, encoding="utf-8").read()
            except OSError:
                text = ""
            ros_modules[path] = any(use in text for use in _ROS_USES)
        if ros_modules[path]:
            item.add_marker(pytest.mark.ros)
            item.add_marker(pytest.mark.flaky(reruns=1, reruns_delay=2))


# The first attempts of tests that pytest-rerunfailures ran again: `-rR` names them, but their
# failure would be lost; it is printed in the summary, so that a flaky test says why it failed.
_rerun_reports: list = []


def pytest_runtest_logreport(report):
    if report.outcome == "rerun":
        _rerun_reports.append(report)


def pytest_terminal_summary(terminalreporter):
    if _rerun_reports:
        terminalreporter.section("first attempts of the rerun tests")
        for report in _rerun_reports:
            terminalreporter.write_line(f"{report.nodeid} ({report.when}):")
            terminalreporter.write_line(report.longreprtext[-4000:])
