"""bench/physics_vs_sim.py: the open-loop reference against MuJoCo (the evidence for the
reference's friction terms), run over a short horizon."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench" / "physics_vs_sim.py"


@pytest.mark.slow  # three short simulations: out of make test-fast
def test_physics_vs_sim_short_run(tmp_path):
    out = tmp_path / "physics_vs_sim.json"
    proc = subprocess.run([sys.executable, str(BENCH), "--out", str(out), "--times", "0.17", "0.5"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = json.loads(out.read_text())
    assert len(rows) == 3 and all(set(r) == {"0.17s", "0.5s"} for r in rows.values())
    with_friction = rows["table + friction (the scenarios), reference with friction"]
    frictionless = rows["table + friction (the scenarios), frictionless reference"]
    assert 0 < with_friction["0.17s"] < frictionless["0.17s"]  # the friction terms track the table robot better
    assert "| simulator, reference |" in proc.stdout
    bad = subprocess.run([sys.executable, str(BENCH), "--out", str(out), "--times", "-1"], capture_output=True,
                         text=True, timeout=120)
    assert bad.returncode == 2 and "--times must be > 0" in bad.stderr
