"""Each shipped checkpoint gives the frozen ensemble of its stored artifact (same inputs, same
seed -> the same [K, H, n] angles to 1e-5 rad), so a change to sampling, physics or loading
that alters what users get is caught; `test/artifacts/shipped_checkpoints.py` regenerates the
artifacts when a checkpoint is deliberately retrained."""
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "artifacts"))
from shipped_checkpoints import artifact_path, frozen_inputs, sample, shipped_checkpoints  # noqa: E402

CHECKPOINTS = shipped_checkpoints()


def test_the_package_ships_checkpoints_and_each_has_an_artifact():
    assert CHECKPOINTS, "no shipped checkpoint found in spirob_predictor/data"
    for checkpoint in CHECKPOINTS:
        assert artifact_path(checkpoint).is_file(), f"no frozen artifact for {checkpoint.name}: run test/artifacts/shipped_checkpoints.py"


@pytest.mark.parametrize("checkpoint", CHECKPOINTS, ids=[c.stem for c in CHECKPOINTS])
def test_shipped_checkpoint_reproduces_its_frozen_ensemble(checkpoint):
    stored = np.load(artifact_path(checkpoint))
    angles = sample(checkpoint, stored["q_hist"], stored["u_hist"], stored["u_future"])
    assert angles.shape == stored["angles"].shape
    assert np.all(np.isfinite(angles))
    assert stored["angles"][:, -1].std(0).max() > 1e-5  # a real ensemble, not K copies
    np.testing.assert_allclose(angles, stored["angles"], rtol=0, atol=1e-5)


def test_frozen_inputs_come_from_the_committed_sample_bag():
    stored = np.load(artifact_path(CHECKPOINTS[0]))
    q_hist, u_hist, u_future = frozen_inputs(stored["q_hist"].shape[0])
    np.testing.assert_array_equal(q_hist, stored["q_hist"])
    np.testing.assert_array_equal(u_future, stored["u_future"])
