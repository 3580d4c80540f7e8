"""config/train/README.md indexes every training config, so a new trial cannot go unlisted."""
from __future__ import annotations

import re
from pathlib import Path

CONFIGS = Path(__file__).resolve().parents[2] / "config" / "train"


def test_every_training_config_is_in_the_index_and_every_listed_one_exists():
    listed = set(re.findall(r"`([\w.]+\.yaml)`", (CONFIGS / "README.md").read_text()))
    present = {p.name for p in CONFIGS.glob("*.yaml")}
    assert present - listed == set(), "configs missing from config/train/README.md"
    assert listed - present == set(), "config/train/README.md lists configs that do not exist"
