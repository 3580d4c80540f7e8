"""The nominal structural reference (eqs. 7-8): inertia and Coriolis terms against autograd
Lagrangian mechanics, tendon torques, joint limits, the fit, and one step against MuJoCo."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from spirob_description import NominalMechanics, default_robot, forward_kinematics
from spirob_predictor.physics.fit import fit_physics, rollout_rmse_mm
from spirob_predictor.physics.reference import PhysicsParams, PhysicsReference

ROBOT = default_robot()


def _kinetic_energy(physics, q, qd):
    jac = torch.autograd.functional.jacobian(lambda x: forward_kinematics(x, ROBOT), q)  # [n, 2, n]
    v = jac @ qd
    w = torch.cumsum(qd, 0)
    return 0.5 * (physics.mass * v.pow(2).sum(-1)).sum() + 0.5 * (physics.inertia * w**2).sum()


def test_mass_matrix_and_bias_match_lagrangian_mechanics():
    physics = PhysicsReference(ROBOT)
    gen = torch.Generator().manual_seed(1)
    q = (torch.rand(23, generator=gen, dtype=torch.float64) - 0.5) * 0.8
    qd = torch.randn(23, generator=gen, dtype=torch.float64)
    m = physics.mass_matrix(q)
    assert torch.allclose(0.5 * qd @ m @ qd, _kinetic_energy(physics, q, qd), rtol=1e-10)
    assert torch.allclose(m, m.T) and torch.linalg.eigvalsh(m).min() > 0
    # C(q, qd) qd = Mdot qd - 1/2 d/dq (qd^T M qd)
    dm = torch.autograd.functional.jacobian(physics.mass_matrix, q)  # [n, n, n]: dM_kl / dq_m
    expected = torch.einsum("klm,m,l->k", dm, qd, qd) - 0.5 * torch.einsum("klm,k,l->m", dm, qd, qd)
    assert torch.allclose(physics.bias_torque(q, qd), expected, atol=1e-9 * float(expected.abs().max()))


def test_tendon_one_curls_positive_and_limits_hold():
    # Frictionless, so the mirror symmetry is exact (stiction keeps a path-dependent trace).
    physics = PhysicsReference(ROBOT, substeps=4,
                               params=PhysicsParams(surface_friction_scale=0.0, internal_friction_scale=0.0))
    q = torch.zeros(2, 23, dtype=torch.float64)
    qd = torch.zeros_like(q)
    u = torch.tensor([[8.0, 0.5], [0.5, 8.0]], dtype=torch.float64)
    for _ in range(120):
        q, qd = physics.integrate(q, qd, u, 1 / 60)
    assert (q[0] > 0.1).all() and (q[1] < -0.1).all()
    assert (q <= physics.upper + 1e-12).all() and (q >= physics.lower - 1e-12).all()
    assert torch.allclose(q[0], -q[1], atol=1e-9)  # mirror-symmetric routing
    # The reference is no part of the autograd graph.
    q_in = torch.zeros(1, 23, requires_grad=True)
    out = physics.next_configuration(q_in, q_in, torch.ones(1, 2), 1 / 60)
    assert not out.requires_grad and out.dtype == torch.float32


def test_friction_damping_matches_jacobians():
    """D_f = sum_i c_i J_i^T J_i over link centres + tendons + hinges, against autograd Jacobians."""
    physics = PhysicsReference(ROBOT, params=PhysicsParams(surface_friction_scale=1.3, internal_friction_scale=0.7))
    gen = torch.Generator().manual_seed(2)
    q = (torch.rand(23, generator=gen, dtype=torch.float64) - 0.5) * 0.8
    qd = torch.randn(23, generator=gen, dtype=torch.float64) * 0.05
    jac_c = torch.autograd.functional.jacobian(lambda x: forward_kinematics(x, ROBOT), q)  # [i, 2, n]
    v = jac_c @ qd
    c = 1.3 * physics.surface_force / torch.sqrt(v.pow(2).sum(-1) + physics.v0**2)
    expected = torch.einsum("idk,idl,i->kl", jac_c, jac_c, c)
    jac_l = physics.routing.jacobian(q)
    ct = 0.7 * physics.tendon_force / torch.sqrt((jac_l @ qd) ** 2 + physics.v0**2)
    expected += torch.einsum("ak,al,a->kl", jac_l, jac_l, ct)
    expected += torch.diag(0.7 * physics.joint_friction / torch.sqrt(qd**2 + physics.w0**2))
    got = physics.friction_damping(q[None], qd[None])[0]
    assert torch.allclose(got, expected, rtol=1e-9, atol=1e-12 * float(expected.abs().max()))
    torque = physics.friction_torque(q, qd)
    assert float(torque @ qd) < 0  # friction only dissipates


def test_friction_holds_the_robot_below_breakaway():
    """A tension difference the cable-hole friction (0.2 N per tendon) can hold leaves the
    robot at rest; the frictionless reference curls under it."""
    u = torch.tensor([0.7, 0.5], dtype=torch.float64)
    moved = {}
    for scale in (0.0, 1.0):
        physics = PhysicsReference(ROBOT, substeps=4, params=PhysicsParams(surface_friction_scale=scale,
                                                                            internal_friction_scale=scale))
        q, qd = torch.zeros(23, dtype=torch.float64), torch.zeros(23, dtype=torch.float64)
        for _ in range(60):
            q, qd = physics.integrate(q, qd, u, 1 / 60)
        moved[scale] = float(q.abs().max())
    assert moved[0.0] > 0.05 and moved[1.0] < 0.1 * moved[0.0], moved


def test_params_of_older_checkpoints_have_no_friction():
    old = {"stiffness_scale": 0.5, "coupling_scale": 1.0, "damping_scale": 1.0, "actuation_gain": [1.0, 1.0]}
    params = PhysicsParams.from_dict(old)
    assert params.surface_friction_scale == 0.0 and params.internal_friction_scale == 0.0
    assert PhysicsParams.from_vector(params.as_vector()) == params
    with pytest.raises(ValueError, match="7 values"):
        PhysicsParams.from_vector([1.0] * 5)


def test_reference_with_friction_follows_the_simulator_on_the_floor():
    """The simulated robot slides on a table: with the nominal friction terms the reference's
    open-loop rollout over the first 2 s of uncurl_recurl stays far closer to MuJoCo than the
    frictionless one (which was the reference before the friction terms)."""
    from spirob_description import get_profile
    from spirob_sim.scenarios import load_scenario
    from spirob_sim.simulator import Simulator

    scenario = dataclasses.replace(load_scenario("actuation_disturbance"), disturbance=None)
    profile = get_profile("uncurl_recurl")
    sim = Simulator(scenario, seed=0)
    state = sim.reset(settle_tensions=profile(np.array([0.0]))[0])
    qs, us = [state.q.copy()], []
    for k in range(120):
        us.append(profile(np.array([k * sim.dt]))[0])
        qs.append(sim.step(us[-1]).q.copy())
    measured = forward_kinematics(np.array(qs), ROBOT)
    errors = {}
    for scale in (0.0, 1.0):
        physics = PhysicsReference(ROBOT, substeps=4, armature_kgm2=1e-5,
                                   params=PhysicsParams(surface_friction_scale=scale, internal_friction_scale=scale))
        q_prev = q_t = torch.as_tensor(qs[0])
        rollout = [q_t]
        for u in us:
            q_prev, q_t = q_t, physics.next_configuration(q_t, q_prev, torch.as_tensor(u), sim.dt)
            rollout.append(q_t)
        predicted = forward_kinematics(torch.stack(rollout).numpy(), ROBOT)
        errors[scale] = float(np.sqrt(((predicted - measured) ** 2).sum(-1).mean())) * 1e3
    assert errors[1.0] < 0.5 * errors[0.0], errors


def test_fit_recovers_scaled_mechanics_from_transitions():
    truth = PhysicsParams(stiffness_scale=1.4, coupling_scale=1.0, damping_scale=0.6, actuation_gain=[0.85, 1.0])
    generator = PhysicsReference(ROBOT, params=truth, substeps=4)
    rng = np.random.default_rng(0)
    dt, runs, steps = 1 / 60, 12, 24
    peak = torch.as_tensor(rng.uniform(1.0, 6.0, (runs, 2)))
    q = torch.zeros(runs, 23, dtype=torch.float64)
    qd = torch.zeros_like(q)
    traj, cmd = [q], []
    for k in range(steps):
        u = 0.5 + peak * min(1.0, k / 12)
        q, qd = generator.integrate(q, qd, u, dt)
        traj.append(q)
        cmd.append(u)
    traj, cmd = torch.stack(traj, 1), torch.stack(cmd, 1)  # [runs, steps + 1, n]; cmd[:, k] leads to traj[:, k + 1]
    window = 8
    q = torch.cat([traj[:, j - 1:j + window + 1] for j in (1, 8, 15)])  # q_{j-1}, q_j, q_{j+1..j+W}
    u = torch.cat([cmd[:, j:j + window] for j in (1, 8, 15)])
    true_err = rollout_rmse_mm(generator, q, u, dt)
    physics = PhysicsReference(ROBOT, substeps=4)
    report = fit_physics(physics, q, u, dt, rounds=2)
    # Even the true parameters drift open loop (the backward-difference velocity is not the
    # full state); the fit must close most of the gap between nominal and true.
    assert report.fitted_rmse_mm < 0.85 * report.nominal_rmse_mm
    assert report.fitted_rmse_mm < 1.2 * true_err
    assert rollout_rmse_mm(physics, q, u, dt) == pytest.approx(report.fitted_rmse_mm)


def test_one_step_matches_mujoco_without_friction():
    """Nominal, frictionless mechanics, no floor: the reference against MuJoCo one interval."""
    import mujoco
    from spirob_sim.mjcf import MjcfOptions, build_mjcf

    mech = dataclasses.replace(NominalMechanics.load(), joint_frictionloss_base_nm=0.0, tendon_frictionloss_n=0.0)
    dt, sub = 1 / 60, 64
    options = MjcfOptions(timestep_s=dt / sub, surface_contacts=False, limit_solref=(2 * dt / sub, 1.0))
    armature = float(getattr(options, "joint_armature_kgm2", 0.0))  # the simulator's hinge armature
    model = mujoco.MjModel.from_xml_string(build_mjcf(ROBOT, mech, options=options))
    data = mujoco.MjData(model)
    hinge_q = [model.joint(n).qposadr[0] for n in ROBOT.joint_names]
    hinge_v = [model.joint(n).dofadr[0] for n in ROBOT.joint_names]
    actuators = [model.actuator(f"tension_{k + 1}").id for k in range(2)]
    physics = PhysicsReference(ROBOT, mech, substeps=16, armature_kgm2=armature)
    rng = np.random.default_rng(3)
    errors, motions = [], []
    for _ in range(6):
        q0 = rng.uniform(-0.25, 0.25, 23)
        qd0 = rng.normal(0, 0.3, 23)
        u = rng.uniform(0.5, 6.0, 2)
        mujoco.mj_resetData(model, data)
        data.qpos[hinge_q], data.qvel[hinge_v], data.ctrl[actuators] = q0, qd0, u
        mujoco.mj_step(model, data, nstep=sub)
        q_mj = data.qpos[hinge_q].copy()
        q_ref, _ = physics.integrate(torch.as_tensor(q0), torch.as_tensor(qd0), torch.as_tensor(u), dt)
        p_ref = forward_kinematics(q_ref.numpy(), ROBOT)
        errors.append(np.sqrt(((p_ref - forward_kinematics(q_mj, ROBOT)) ** 2).sum(-1).mean()))
        motions.append(np.sqrt(((forward_kinematics(q0, ROBOT) - forward_kinematics(q_mj, ROBOT)) ** 2).sum(-1).mean()))
    # The one-step error is a small fraction of the one-step motion.
    assert np.mean(errors) < 0.1 * np.mean(motions), (errors, motions)


@pytest.mark.parametrize("substeps, armature, params", [
    (1, 0.0, PhysicsParams(coupling_scale=1.6, damping_scale=1.25, surface_friction_scale=0.9,
                           internal_friction_scale=1.25)),
    (4, 1e-6, PhysicsParams(stiffness_scale=0.7, actuation_gain=[1.2, 0.8])),
    (2, 0.0, PhysicsParams(surface_friction_scale=0.0, internal_friction_scale=0.0)),
])
def test_compiled_chain_kernel_equals_the_torch_reference(substeps, armature, params):
    """The O(n) kernel (physics/fast.py) against the dense Cholesky path it replaces: one step
    from random states (some at and beyond the joint limits, 13 rows: a partial SIMD block,
    leading shape [13] and [3, 5]) and a 90-step rollout that curls into the limits."""
    from spirob_predictor.physics import fast
    physics = PhysicsReference(ROBOT, params=params, substeps=substeps, armature_kgm2=armature)
    assert fast.chain_kernel() is not None, fast.kernel_error()
    gen = torch.Generator().manual_seed(5)
    q = (torch.rand(13, 23, generator=gen, dtype=torch.float64) - 0.5) * 1.6
    q[:3] = physics.upper - 0.002 * torch.arange(3, dtype=torch.float64)[:, None]
    q[3] = physics.lower + 1e-4
    qd = torch.randn(13, 23, generator=gen, dtype=torch.float64) * 2
    u = torch.rand(13, 2, generator=gen, dtype=torch.float64) * 10 - 1  # some pushes: clipped to 0
    fast_q, fast_qd = physics.integrate(q, qd, u, 1 / 60)
    ref_q, ref_qd = physics.integrate(q, qd, u, 1 / 60, reference=True)
    assert (ref_q - q).abs().max() > 0.05  # a real step
    assert torch.allclose(fast_q, ref_q, rtol=0, atol=1e-12) and torch.allclose(fast_qd, ref_qd, rtol=0, atol=1e-9)
    grid_q, _ = physics.integrate(q[:12].reshape(3, 4, 23), qd[:12].reshape(3, 4, 23), u[:12].reshape(3, 4, 2), 1 / 60)
    assert torch.allclose(grid_q.reshape(12, 23), ref_q[:12], rtol=0, atol=1e-12)
    # float32 rows (the predictor's call) give the reference's float32 result.
    q32, prev32, u32 = q.float(), (q - qd / 60).float(), u.float()
    fast32 = physics.next_configuration(q32, prev32, u32, 1 / 60)
    physics.fast = False
    ref32 = physics.next_configuration(q32, prev32, u32, 1 / 60)
    physics.fast = True
    assert fast32.dtype == torch.float32 and torch.allclose(fast32, ref32, rtol=0, atol=1e-6)
    # A rollout: tendon 1 curls the robot into its limits, then tendon 2 pulls it back.
    states = {}
    for reference in (False, True):
        qs, qds = torch.zeros(2, 23, dtype=torch.float64), torch.zeros(2, 23, dtype=torch.float64)
        for j in range(90):
            cmd = torch.tensor([[9.0, 0.3], [0.3, 4.0]] if j < 60 else [[0.3, 9.0], [4.0, 4.0]], dtype=torch.float64)
            qs, qds = physics.integrate(qs, qds, cmd, 1 / 60, reference=reference)
        states[reference] = qs
    assert torch.allclose(states[False], states[True], rtol=0, atol=1e-6)
    # The kernel's constants follow a params swap (the fit assigns physics.params).
    physics.params = PhysicsParams(damping_scale=3.0)
    assert torch.allclose(physics.integrate(q, qd, u, 1 / 60)[0], physics.integrate(q, qd, u, 1 / 60, reference=True)[0],
                          rtol=0, atol=1e-12)


def test_without_a_compiler_the_reference_warns_and_keeps_the_torch_path(no_compiler):
    from spirob_predictor.physics import fast
    with pytest.warns(RuntimeWarning, match="kernels unavailable"):
        assert fast.chain_kernel() is None
    physics = PhysicsReference(ROBOT)
    q = torch.full((3, 23), 0.1, dtype=torch.float64)
    out = physics.integrate(q, torch.zeros_like(q), torch.ones(3, 2, dtype=torch.float64), 1 / 60)
    assert torch.equal(out[0], physics.integrate(q, torch.zeros_like(q), torch.ones(3, 2, dtype=torch.float64), 1 / 60,
                                                 reference=True)[0])
