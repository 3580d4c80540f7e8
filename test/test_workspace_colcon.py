"""The workspace builds with colcon (as on a lab machine) and installs every executable
where `ros2 run <pkg> <exe>` looks for it: install/<pkg>/lib/<pkg>/<exe>."""
import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["spirob_description", "spirob_msgs_py", "spirob_sim", "spirob_hardware", "spirob_predictor"]


def console_scripts(setup_py: Path) -> list[str]:
    """Executable names declared in a setup.py, read from its source (no import)."""
    tree = ast.parse(setup_py.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == "console_scripts":
                    return [ast.literal_eval(e).split("=")[0].strip() for e in value.elts]
    return []


@pytest.mark.slow  # tens of seconds: out of make test-fast, in make test
def test_colcon_build_installs_every_executable(tmp_path):
    colcon = Path(sys.executable).parent / "colcon"
    src = tmp_path / "src"
    shutil.copytree(ROOT / "src", src, symlinks=False,
                    ignore=shutil.ignore_patterns("*.egg-info", "__pycache__"))
    # The packages' data links point at the workspace's config/: keep that layout.
    shutil.copytree(ROOT / "config", tmp_path / "config")
    result = subprocess.run([str(colcon), "build", "--base-paths", "src"], cwd=tmp_path,
                            capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    found = 0
    for pkg in PACKAGES:
        assert (tmp_path / "install" / pkg / "share" / pkg / "package.xml").is_file()
        assert (tmp_path / "install" / pkg / "share" / "ament_index" / "resource_index" / "packages" / pkg).is_file()
        for exe in console_scripts(ROOT / "src" / pkg / "setup.py"):
            path = tmp_path / "install" / pkg / "lib" / pkg / exe
            assert path.is_file() and os.access(path, os.X_OK), f"{pkg}: {exe} not installed at {path}"
            found += 1
    assert found >= 1
    # colcon-bash writes the setup script the README sources; it puts every package on the paths.
    assert (tmp_path / "install" / "setup.bash").is_file()
    env = subprocess.run(["bash", "-c", "source install/setup.bash && echo $AMENT_PREFIX_PATH"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=60)
    assert env.returncode == 0 and all(str(tmp_path / "install" / pkg) in env.stdout for pkg in PACKAGES), env
    for pkg, files in (("spirob_predictor", ["launch/sim_bringup.launch.py", "config/predictor_node.yaml"]),
                       ("spirob_hardware", ["launch/hardware_bringup.launch.py", "config/camera_node.yaml"]),
                       ("spirob_sim", ["config/sim_node.yaml"])):
        for rel in files:
            assert (tmp_path / "install" / pkg / "share" / pkg / rel).is_file(), f"{pkg}: {rel} not installed"
    # The installed description carries its data (mechanics, camera) and loads from the install space.
    site = next((tmp_path / "install" / "spirob_description" / "lib").glob("python*/site-packages"))
    code = "from spirob_description import NominalMechanics as M; print(M.load().winch_radius_m)"
    out = subprocess.run([sys.executable, "-c", code], env={**os.environ, "PYTHONPATH": str(site)},
                         cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and float(out.stdout.strip()) > 0, out.stderr
