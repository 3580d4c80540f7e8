"""Open-loop physics reference against the MuJoCo simulator, with and without friction terms.

Why: the fitted reference of the first results was degenerate (stiffness and gains at 1-5 % of
nominal). This shows where the frictionless reference departs from the simulated robot and
what the friction terms (link-table, cable-hole, hinge Coulomb friction) recover. One
undisturbed execution of uncurl_recurl (actuation_disturbance's command, nominal mechanics),
the reference rolled out open loop from the same settled start under the same commands at
nominal parameters; RMS link-centre distance (mm) at a few times.

    .venv/bin/python bench/physics_vs_sim.py [--out results/physics_vs_sim.json] [--times 0.17 1 2 3 5]
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import torch

from spirob_description import NominalMechanics, default_robot, forward_kinematics, get_profile
from spirob_predictor.physics.reference import PhysicsParams, PhysicsReference
from spirob_sim.mjcf import MjcfOptions
from spirob_sim.scenarios import load_scenario
from spirob_sim.simulator import Simulator

TIMES_S = (0.17, 1.0, 2.0, 3.0, 5.0)


def simulate(options: MjcfOptions | None, mechanics: NominalMechanics, steps: int):
    scenario = dataclasses.replace(load_scenario("actuation_disturbance"), disturbance=None)
    profile = get_profile("uncurl_recurl")
    sim = Simulator(scenario, seed=0, options=options, mechanics=mechanics)
    state = sim.reset(settle_tensions=profile(np.array([0.0]))[0])
    qs, us = [state.q.copy()], []
    for k in range(steps):
        us.append(profile(np.array([k * sim.dt]))[0])
        qs.append(sim.step(us[-1]).q.copy())
    return np.array(qs), np.array(us), sim.dt


def reference_rollout(q0: np.ndarray, u: np.ndarray, dt: float, params: PhysicsParams,
                      mechanics: NominalMechanics) -> np.ndarray:
    physics = PhysicsReference(default_robot(), mechanics, params, substeps=4, armature_kgm2=1e-5)
    q_prev = q_t = torch.as_tensor(q0)
    out = [q_t]
    for u_k in u:
        q_prev, q_t = q_t, physics.next_configuration(q_t, q_prev, torch.as_tensor(u_k), dt)
        out.append(q_t)
    return torch.stack(out).numpy()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("results/physics_vs_sim.json"))
    parser.add_argument("--times", type=float, nargs="+", default=list(TIMES_S),
                        help="rollout times (s) at which the error is reported")
    args = parser.parse_args(argv)
    times = sorted(args.times)
    if times[0] <= 0:
        parser.error(f"--times must be > 0, got {args.times}")
    robot, mechanics = default_robot(), NominalMechanics.load()
    frictionless = dataclasses.replace(mechanics, tendon_frictionloss_n=0.0, joint_frictionloss_base_nm=0.0)
    steps = int(round(max(times) * 60)) + 1
    no_friction = PhysicsParams(surface_friction_scale=0.0, internal_friction_scale=0.0)
    cases = {  # simulator variant, reference params
        "table + friction (the scenarios), reference with friction": (None, mechanics, PhysicsParams()),
        "table + friction (the scenarios), frictionless reference": (None, mechanics, no_friction),
        "no table, no friction, frictionless reference": (MjcfOptions(surface_contacts=False), frictionless,
                                                          no_friction),
    }
    rows = {}
    for name, (options, sim_mechanics, params) in cases.items():
        q, u, dt = simulate(options, sim_mechanics, steps)
        predicted = reference_rollout(q[0], u, dt, params, mechanics)
        err = np.sqrt(((forward_kinematics(predicted, robot) - forward_kinematics(q, robot)) ** 2).sum(-1).mean(-1))
        rows[name] = {f"{t:g}s": float(err[int(round(t / dt))] * 1e3) for t in times}
    lines = ["| simulator, reference | " + " | ".join(f"{t:g} s" for t in times) + " |",
             "|---|" + "---:|" * len(times)]
    lines += [f"| {name} | " + " | ".join(f"{v:.1f}" for v in row.values()) + " |" for name, row in rows.items()]
    print("\n".join(lines))
    args.out.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
