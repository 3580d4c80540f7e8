"""The soak and fault bench (bench/bench_soak.py) in its short form: the real chain over DDS
survives a sim restart and a garbage flood, and a short soak publishes ensembles and stops
cleanly. The figures (gaps, latency, RSS growth) depend on the machine's load; this checks
what must hold whatever the load."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.ros]
ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.timeout(600)
def test_short_soak_restart_and_flood(tmp_path):
    out = tmp_path / "soak.json"
    result = subprocess.run([sys.executable, str(ROOT / "bench/bench_soak.py"), "a", "b", "e", "--minutes", "0.5",
                             "--seconds", "5", "--domain", os.environ["ROS_DOMAIN_ID"], "--json", str(out)],
                            capture_output=True, text=True, timeout=580)
    assert result.returncode == 0, result.stderr[-3000:]
    tables = json.loads(out.read_text())
    soak, restart, flood = tables["a"], tables["b"], tables["e"]
    assert int(soak["ensembles received"].split()[0]) > 0
    assert soak["all nodes alive at the end"] == "True"
    clean = str({"sim_node": 0, "command_player": 0, "predictor_node": 0})
    assert soak["exit codes (SIGINT)"] == str({"sim_node": 0, "command_player": 0, "predictor_node": 0,
                                                  "recorder_node": 0})
    assert "ensemble 0" not in soak["recorder: messages in bag by topic"]
    shown = json.dumps(restart, indent=1)
    assert restart["resumed"] == "True" and restart["exit codes (SIGINT)"] == clean, shown
    assert "gap" in restart["predictor resets before / after"], shown
    logged = restart["predictor's state-change log lines after the kill"]  # each change logged once
    assert "history reset" in logged and "state: predicting" in logged.rsplit("history reset", 1)[1], logged
    assert flood["all nodes alive"] == "True" and flood["resumed"] == "True" and flood["exit codes (SIGINT)"] == clean
    rejected = flood["rejected by reason"]
    for reason in ("command_out_of_range", "non_finite", "unknown_names", "bad_plan"):
        assert reason in rejected, rejected
