"""Test-wide isolation: every test process keeps DDS on loopback and in a domain of its own."""
import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("MUJOCO_GL", "egl")
# One DDS domain per pytest-xdist worker (gw0 -> 60, gw1 -> 61, ...) so tests cannot cross-talk.
_worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
# SPIROB_TEST_DOMAIN_BASE lets several suites run side by side on one machine.
_base = int(os.environ.get("SPIROB_TEST_DOMAIN_BASE", "60"))
os.environ["ROS_DOMAIN_ID"] = str(_base + int(_worker.removeprefix("gw") or 0))
