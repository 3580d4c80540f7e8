"""Every core module imports with rclpy and the ROS message packages absent (ARCHITECTURE:
core modules are plain Python, usable for training and analysis on a machine without ROS).
Only the wire layer's ROS side and the node modules may import them."""
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGES = ("spirob_description", "spirob_msgs_py", "spirob_sim", "spirob_hardware", "spirob_predictor")
#: Modules that are ROS by role: node shells, the node entry point and its helpers, QoS, bring-up.
ROS_SIDE = {
    "spirob_msgs_py.node_main", "spirob_msgs_py.node_support", "spirob_msgs_py.qos",
    "spirob_sim.sim_node",
    "spirob_hardware.camera_node", "spirob_hardware.command_player", "spirob_hardware.j60_driver_node",
    "spirob_predictor.apps.bringup", "spirob_predictor.runtime.nodes",
}

BLOCKER = """
import importlib.abc, sys
class NoRos(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        top = name.split('.')[0]
        if top in ('rclpy', 'rcl_interfaces', 'builtin_interfaces', 'rosidl_runtime_py') or top.endswith('_msgs'):
            raise ModuleNotFoundError(f'No module named {name!r} (blocked: ROS absent)')
sys.meta_path.insert(0, NoRos())
import importlib, traceback
failed = []
for name in sys.argv[1:]:
    try:
        importlib.import_module(name)
    except Exception as err:
        failed.append(f'{name}: {type(err).__name__}: {err}')
print('\\n'.join(failed))
"""


def core_modules() -> list[str]:
    names = []
    for package in PACKAGES:
        for path in sorted((SRC / package / package).rglob("*.py")):
            rel = path.relative_to(SRC / package).with_suffix("")
            name = ".".join(rel.parts).removesuffix(".__init__")
            if not any(name == r or name.startswith(r + ".") for r in ROS_SIDE):
                names.append(name)
    return names


def test_ros_side_list_names_existing_modules():
    for name in ROS_SIDE:
        parts = name.split(".")
        base = SRC / parts[0] / Path(*parts)
        assert base.with_suffix(".py").is_file() or (base / "__init__.py").is_file(), name


def test_every_core_module_imports_without_rclpy():
    modules = core_modules()
    assert len(modules) > 40  # the walk found the packages
    out = subprocess.run([sys.executable, "-c", BLOCKER, *modules], capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "", f"core modules that need ROS:\n{out.stdout}"
