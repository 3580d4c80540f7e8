"""projection_limits_rule.md's decision table for a shipped online file: the file (nominal limits) and its
copy with the data limits (selection_es.variant_table; scored by projection_limits_online.sh).

    .venv/bin/python results/heldout_seeds_flow_online/projection_limits_online.py friction_variation [_fp32]
"""
from __future__ import annotations

import sys
from pathlib import Path

from selection_es import variant_table

HERE = Path(__file__).resolve().parent
OUT = HERE / "projection_limits"


def main() -> None:
    sc, tag = sys.argv[1], (sys.argv[2] if len(sys.argv) > 2 else "")  # tag "_fp32": the float32 held-out report
    stems = {limits: (lambda k, limits=limits: OUT / f"{sc}_{limits}_eval{k}") for limits in ("nominal", "data")}
    text = variant_table(f"# The shipped online file for {sc}: nominal against data projection limits "
                         "(projection_limits_rule.md)", "limits", stems, "the file's sampling", tag)
    (HERE / f"projection_limits_online_{sc}{tag}.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
