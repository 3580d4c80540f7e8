"""Every scenario's MuJoCo model loads and steps through each of its command profiles with no
MuJoCo warning (the model test of MuJoCo Menagerie): a warning (contact buffer full, bad
inertia, unstable integration, ...) would corrupt every dataset drawn from that model."""
import mujoco
import numpy as np
import pytest

from spirob_description import get_profile
from spirob_sim.scenarios import load_scenario, scenario_names
from spirob_sim.simulator import Simulator


def warnings_of(sim: Simulator) -> dict[str, int]:
    return {mujoco.mjtWarning(i).name: int(sim.data.warning[i].number)
            for i in range(mujoco.mjtWarning.mjNWARNING.value) if sim.data.warning[i].number}


@pytest.mark.parametrize("name", scenario_names())
def test_scenario_model_steps_every_profile_without_warnings(name):
    scenario = load_scenario(name)
    for profile_name in scenario.profiles:
        profile = get_profile(profile_name)
        with Simulator(scenario, seed=3) as sim:
            assert sim.model.nu == 2  # the two tendon actuators
            assert warnings_of(sim) == {}, f"{name}: warnings after reset"
            for k in range(int(round(min(profile.duration_s, 3.0) / sim.dt))):
                sim.step(profile(k * sim.dt)[0])
            assert np.all(np.isfinite(sim.state.q))
            assert warnings_of(sim) == {}, f"{name}/{profile_name}: MuJoCo warnings while stepping"
