"""The lab-machine launch files (launch_ros does not exist here): they compile, define
generate_launch_description, and every SpiRob node they start is a declared console script
whose parameter file exists."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LAUNCH_FILES = [ROOT / "src/spirob_predictor/launch/sim_bringup.launch.py",
                ROOT / "src/spirob_hardware/launch/hardware_bringup.launch.py"]


def console_scripts(package):
    tree = ast.parse((ROOT / "src" / package / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == "console_scripts":
                    return {ast.literal_eval(e).split("=")[0].strip() for e in value.elts}
    return set()


def calls(tree, names):
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in names:
            yield node


def started_nodes(tree):
    for call in calls(tree, {"Node", "LifecycleNode"}):
        kw = {k.arg: k.value.value for k in call.keywords if isinstance(k.value, ast.Constant)}
        yield kw["package"], kw["executable"]


def param_files(tree):
    for call in calls(tree, {"params"}):
        yield tuple(a.value for a in call.args)


def test_launch_files_compile_and_define_generate_launch_description():
    for path in LAUNCH_FILES:
        source = path.read_text()
        compile(source, str(path), "exec")
        tree = ast.parse(source)
        assert any(isinstance(n, ast.FunctionDef) and n.name == "generate_launch_description" for n in tree.body), path
        assert path.name.endswith(".launch.py")  # installed by setup.py's glob('launch/*.py')


def test_launched_spirob_nodes_exist_with_their_parameter_files():
    seen = set()
    for path in LAUNCH_FILES:
        tree = ast.parse(path.read_text())
        for package, executable in started_nodes(tree):
            if not package.startswith("spirob_"):
                continue  # third-party drivers (v4l2_camera) come from the lab machine's ROS install
            seen.add((package, executable))
            assert executable in console_scripts(package), f"{path.name} starts {package}/{executable}, not a console script"
        for package, node in param_files(tree):
            assert (ROOT / "src" / package / "config" / f"{node}.yaml").is_file(), \
                f"{path.name} loads {package}/config/{node}.yaml, which does not exist"
    assert {("spirob_hardware", "command_player"), ("spirob_predictor", "recorder_node"),
            ("spirob_predictor", "ensemble_monitor"), ("spirob_hardware", "j60_driver_node"), ("spirob_sim", "sim_node"),
            ("spirob_predictor", "predictor_node")} <= seen


def test_launch_files_record_only_when_asked():
    """`record` defaults to false, and the recorder's default folder is under bags/."""
    for path in LAUNCH_FILES:
        tree = ast.parse(path.read_text())
        args = {call.args[0].value: {k.arg: k.value.value for k in call.keywords if isinstance(k.value, ast.Constant)}
                for call in calls(tree, {"DeclareLaunchArgument"})}
        assert args["record"]["default_value"] == "false", path.name
        assert args["bag"]["default_value"] == "" and "bags/recordings" in args["bag"]["description"], path.name
