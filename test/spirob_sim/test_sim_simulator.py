"""Simulator behaviour: curl direction, limits under maximal tension, seeds, input checks."""
import numpy as np
import pytest

from spirob_description import get_profile
from spirob_sim.scenarios import NOMINAL, load_scenario
from spirob_sim.simulator import Simulator


def _run(sim, tensions, steps):
    return np.array([sim.step(tensions).q for _ in range(steps)])


def test_tendon_one_curls_positive_and_tendon_two_negative():
    sim = Simulator(NOMINAL, 0)
    q1 = _run(sim, [3.0, 0.5], 60)[-1]
    tip1 = sim.state.link_centers_m[-1]
    sim.reset()
    q2 = _run(sim, [0.5, 3.0], 60)[-1]
    tip2 = sim.state.link_centers_m[-1]
    assert q1.min() > -0.01 and q1.sum() > 3.0 and tip1[1] > 0.05
    assert q2.max() < 0.01 and q2.sum() < -3.0 and tip2[1] < -0.05
    # Tip first: the distal joints bend more than the proximal ones.
    assert q1[-5:].mean() > 1.5 * q1[:5].mean()


@pytest.mark.parametrize("tendon", [0, 1])
def test_limits_hold_under_maximal_tension(tendon):
    sim = Simulator(NOMINAL, 0)
    t_max = sim.mechanics.tension_max_n
    worst = 0.0
    for k in range(6 * 60):  # ramp 0.5 N -> tension_max_n in 5 s, then hold it
        tensions = [0.5, 0.5]
        tensions[tendon] = min(t_max, 0.5 + (t_max - 0.5) * k / 300)
        q = sim.step(tensions).q
        worst = max(worst, float(np.max(np.maximum(q - sim.robot.upper, sim.robot.lower - q))))
    assert np.all(np.isfinite(sim.state.qdot))
    assert abs(sim.state.q).min() > np.radians(25)  # fully curled against the limits ...
    assert np.degrees(worst) < 0.5  # ... and never more than 0.5 deg beyond them


def test_same_seed_identical_and_other_seed_differs_in_friction_variation():
    scenario = load_scenario("friction_variation")
    u = get_profile("curl")(np.arange(60) / 60.0)

    def run(seed):
        sim = Simulator(scenario, seed)
        sim.reset(settle_tensions=u[0])
        return np.array([sim.step(uk).q for uk in u]), sim.hidden

    qa, ha = run(11)
    qb, hb = run(11)
    qc, hc = run(12)
    np.testing.assert_array_equal(qa, qb)
    np.testing.assert_array_equal(ha.joint_frictionloss_nm, hb.joint_frictionloss_nm)
    assert not np.allclose(ha.joint_damping_nms_per_rad, hc.joint_damping_nms_per_rad)
    assert np.abs(qa[-1] - qc[-1]).max() > np.radians(1.0)  # same command, different motion


def test_actuation_disturbance_perturbs_applied_tension_only():
    scenario = load_scenario("actuation_disturbance")
    sim = Simulator(scenario, 3)
    sim.reset(settle_tensions=[5.0, 0.5])
    assert sim.state.q.mean() > np.radians(10)  # the curled start
    states = [sim.step([2.0, 1.0]) for _ in range(60)]
    applied = np.array([s.applied_tension_n for s in states])
    command = np.array([s.command_tension_n for s in states])
    np.testing.assert_array_equal(command, np.tile([2.0, 1.0], (60, 1)))
    deviation = applied - command
    assert 0.02 < deviation.std() < 0.5  # small ...
    assert np.corrcoef(deviation[:-1, 0], deviation[1:, 0])[0, 1] > 0.8  # ... and temporally correlated


@pytest.mark.parametrize("bad, message", [([1.0], "shape"), ([np.nan, 1.0], "finite"), ([-0.1, 1.0], "pull"),
                                          ([1.0, 1e3], "pull")])
def test_bad_tensions_raise_clear_errors(bad, message):
    sim = Simulator(NOMINAL, 0)
    with pytest.raises(ValueError, match=message):
        sim.step(bad)
    with pytest.raises(ValueError, match="joint limits"):
        sim.reset(q0=np.full(sim.robot.n_joints, 1.0))


def test_a_joint_state_set_mid_execution_is_where_the_robot_goes_on_from():
    """set_joint_state: the hinges jump to q (rates qdot), the rest of the state stays, and the
    robot moves on from there as it would from that state; the same state twice, the same future;
    a state past the limits is refused."""
    scenario = load_scenario("friction_variation")
    profile = get_profile("curl")
    u = profile(np.arange(120) * scenario.dt_s)

    def run(q_set=None):
        sim = Simulator(scenario, 5)
        sim.reset(settle_tensions=u[0])
        for k in range(60):
            sim.step(u[k])
        if q_set is not None:
            state = sim.set_joint_state(q_set, np.zeros(sim.robot.n_joints))
            np.testing.assert_array_equal(state.q, q_set)
            assert state.t_s == pytest.approx(60 * scenario.dt_s)  # the clock stays
        return np.stack([sim.step(u[k]).q for k in range(60, 120)])

    natural = run()
    q_set = np.zeros(23)  # straight again, half-way into a curl
    moved = run(q_set)
    np.testing.assert_array_equal(moved, run(q_set))
    assert np.abs(moved[0] - q_set).max() < 0.05  # it goes on from where it was put
    assert np.abs(moved[4] - natural[4]).max() > 0.1  # and not from where it had been
    assert np.abs(moved[-1] - natural[-1]).max() < 0.05  # the curl takes it back within 1 s
    sim = Simulator(scenario, 5)
    with pytest.raises(ValueError, match="past the joint limits"):
        sim.set_joint_state(np.full(23, 2.0), np.zeros(23))
    with pytest.raises(ValueError, match="finite"):
        sim.set_joint_state(np.full(23, np.nan), np.zeros(23))
