"""The committed results/README-tables.md is what spirob-tables writes from the committed results: a
result folder added, or a row of results/heldout_tables.yaml changed, without regenerating the tables
fails here instead of leaving a stale table in the repository."""
from pathlib import Path

from spirob_predictor.evaluation import tables

ROOT = Path(__file__).resolve().parents[2]
FIGURE = "## Five-second fans side by side"  # drawn only where the ensembles are (not committed)


def test_committed_tables_match_the_committed_results(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)  # the folders are named relative to the repository, as the README's command runs
    out = tables.write_tables(["results", "results/seeds"], tmp_path / "README-tables.md", figure=False,
                              heldout_tables="results/heldout_tables.yaml")
    committed = (ROOT / "results" / "README-tables.md").read_text().split(FIGURE)[0].rstrip()
    assert out.read_text().rstrip() == committed, (
        "results/README-tables.md is stale: run .venv/bin/spirob-tables --results results results/seeds "
        "--heldout-tables results/heldout_tables.yaml")
    assert "### The best paper-size recipe of each type, three training seeds" in committed
