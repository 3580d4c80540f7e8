"""source_scale_online_rule.md's decision table for a shipped online file at each source scale
(selection_es.variant_table; scored by source_scale_online.sh).

    .venv/bin/python results/heldout_seeds_flow_online/source_scale_online.py friction_variation [_fp32]
"""
from __future__ import annotations

import sys
from pathlib import Path

from selection_es import variant_table

HERE = Path(__file__).resolve().parent
SCALES = ("0.8", "0.9", "1", "1.1", "1.2", "1.3")
# s = 1 is the shipped file, scored by projection_limits_online.sh (the friction file projects onto
# the nominal limits, the actuation file onto the data limits).
SHIPPED = {"friction_variation": "nominal", "actuation_disturbance": "data"}


def stem(sc: str, scale: str, k: int) -> Path:
    if scale == "1":
        return HERE / "projection_limits" / f"{sc}_{SHIPPED[sc]}_eval{k}"
    return HERE / "source_scale" / f"{sc}_scale{scale}_eval{k}"


def main() -> None:
    sc, tag = sys.argv[1], (sys.argv[2] if len(sys.argv) > 2 else "")  # tag "_fp32": the float32 held-out report
    stems = {scale: (lambda k, scale=scale: stem(sc, scale, k)) for scale in SCALES}
    text = variant_table(f"# The shipped online file for {sc} at other source scales (source_scale_online_rule.md)",
                         "s", stems, "the file's sampling but for the source scale s", tag)
    (HERE / f"source_scale_online_{sc}{tag}.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
