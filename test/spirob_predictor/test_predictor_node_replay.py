"""player_node replays a simulated execution (bags/samples) into a running predictor_node: the
ensembles it publishes are conditioned on the bag (stamped with its joint states, after a
full history) and the first one is exactly what the same checkpoint samples offline from the
bag's history and commands with the node's seed."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from std_msgs.msg import Float32MultiArray

from ros_helpers import NodeProcess, TestNode
from spirob_description import forward_kinematics
from spirob_msgs_py.bags import read_bag_arrays
from spirob_msgs_py.codecs import decode_ensemble
from spirob_msgs_py.qos import ensemble_qos
from spirob_predictor.checkpoint import load_forecaster

ROOT = Path(__file__).resolve().parents[2]
BAG = ROOT / "bags/samples/friction_variation/test/000_curl"
K, HORIZON_S = 4, 0.5

from test_predictor_node import tiny_checkpoint  # noqa: E402,F401  (the module-scoped fixture)


def offline_candidates(checkpoint: Path, t: np.ndarray, q: np.ndarray, u: np.ndarray, i: int):
    """What the node may have sampled at bag index i: it knows the commands up to some index
    c >= i (commands and joint states arrive interleaved) and holds u[c] after it."""
    torch.set_num_threads(1)
    forecaster = load_forecaster(checkpoint)
    L, h = forecaster.history_length, round(HORIZON_S * 60)
    q_hist = torch.as_tensor(q[i - L + 1:i + 1], dtype=torch.float32)
    u_hist = torch.as_tensor(u[i - L:i], dtype=torch.float32)
    for c in range(i, min(i + 8, len(t))):
        index = np.minimum(np.arange(i, i + h), c)
        u_future = torch.as_tensor(u[index], dtype=torch.float32)
        yield forecaster.rollout(q_hist, u_hist, u_future, K, torch.Generator().manual_seed(0)).numpy()


def test_replayed_execution_feeds_the_predictor(tiny_checkpoint):
    bag = read_bag_arrays(BAG)
    params = {"checkpoint": str(tiny_checkpoint), "K": K, "horizon_s": HORIZON_S, "period": 0.25, "seed": 0,
              "threads": 1}
    with NodeProcess("predictor_node", params) as predictor, TestNode("replay_check") as test:
        ensembles = test.collect(Float32MultiArray, "prediction/ensemble", ensemble_qos())
        test.spin_until(lambda: test.node.count_subscribers("/spirob/joint_states") > 0, 30.0,
                        "the predictor's subscriptions", predictor)
        with NodeProcess("player_node", {"bag": str(BAG), "rate": 1.0, "start_delay_s": 0.5,
                                         "wait_for_subscribers": 1,
                                         "topics": ["/spirob/joint_states", "/spirob/tendon_command"]}) as player:
            test.spin_until(lambda: not player.running(), 30.0, "the replay to end")
            assert player.proc.returncode == 0, player.output()
        test.spin_until(lambda: len(ensembles) >= 3, 10.0, "ensembles of the replay", predictor)
        assert predictor.stop() == 0
    decoded = [decode_ensemble(m) for m in ensembles]
    L = 6
    for e in decoded:
        i = int(np.argmin(np.abs(bag.t - e.stamp_s)))
        assert abs(bag.t[i] - e.stamp_s) < 1e-6 and i >= L, f"stamp {e.stamp_s} is not a bag stamp after a full history"
        assert e.positions.shape == (K, 30, 23, 2) and np.isfinite(e.positions).all()
        np.testing.assert_allclose(e.positions, forward_kinematics(e.angles.astype(float)), atol=2e-6)
    first = decoded[0]
    i = int(np.argmin(np.abs(bag.t - first.stamp_s)))
    errors = [np.abs(c - first.angles).max() for c in offline_candidates(tiny_checkpoint, bag.t, bag.q, bag.u, i)]
    assert min(errors) < 1e-5, f"no offline rollout reproduces the first ensemble (errors {errors})"
