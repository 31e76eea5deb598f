"""The artificial conduction (tisph/physics/conduction.py): heat flows down the u gradient, total energy stays
exact, nothing changes where it must vanish, and bad input is one line."""
import dataclasses

import numpy as np
import pytest

from tisph.config import SimConfig
from tisph.core.simulation import Simulation
from tisph.errors import ConfigError
from tisph.scene import InitialState
from support import random_box_state
from test_density import _contact_at_rest
from test_methods import _rates


def _du(cfg, st):
    return Simulation(cfg, st).reals.to_numpy(("du",))["du"]


@pytest.mark.parametrize("speed", ["pressure", "velocity"])
def test_conduction_keeps_total_energy_exact(cpu64, speed):
    # Given random particles (u, rho, v, h all varying) and the conduction on,
    for method in ("classic", "riemann", "riemann-muscl"):
        cfg, st = random_box_state(2, 16, seed=21, h_spread=0.3, method=method)
        cfg = dataclasses.replace(cfg, conduction=1.0, conduction_speed=speed)
        sim = Simulation(cfg, st)
        # When the force pass runs, Then the momentum and total energy rates are 0 to round-off (the pair term
        # m_i m_j k_ij (u_i - u_j) fw r is antisymmetric; 1e-13 as in test_methods.py),
        mom, energy = _rates(sim)
        assert mom < 1e-13 and energy < 1e-13, (method, speed)
        # and the conduction did change du (it is not switched off by accident).
        du_off = _du(dataclasses.replace(cfg, conduction=0.0), st)
        du_on = sim.reals.to_numpy(("du",))["du"]
        assert np.abs(du_on - du_off).max() > 1e-6 * np.abs(du_off).max(), (method, speed)


@pytest.mark.parametrize("speed", ["pressure", "velocity"])
def test_heat_flows_from_hot_to_cold(cpu64, speed):
    # Given a 1D walled lattice of one density at rest, hot (u = 2) on the left and cold (u = 1) on the right,
    # moving together to the right for the velocity-based speed (v_ij = 0, so give the hot side a push towards
    # the cold one: approach speed 0.5),
    cfg, st = _contact_at_rest(1, "mass", "riemann", n_side=40)
    m = np.full(len(st.x), st.m.max())
    hot = st.x[:, 0] < 0.5
    v = np.where(hot[:, None], 0.5, 0.0) if speed == "velocity" else st.v
    st = InitialState(x=st.x, v=v, m=m, rho=np.ones(len(m)), p=np.where(hot, 2.0, 1.0) * 0.4, h=st.h)
    off = _du(cfg, st)
    on = _du(dataclasses.replace(cfg, conduction=1.0, conduction_speed=speed), st)
    # When the conduction is on, Then it cools the hot particles next to the jump and heats the cold ones (a
    # flux down the u gradient), and leaves the particles farther than the kernel's support (3 h) alone: their
    # du changes only at round-off (fast-math compiles the pass with the extra term differently; the pressure
    # terms there are p V |grad W| ~ 10 and cancel, so 1e-12 is round-off).
    x = st.x[:, 0]
    near = np.abs(x - 0.5) < 1.3 * 3 * 0.5 / 40
    assert np.all((on - off)[near & hot] < 0) and np.all((on - off)[near & ~hot] > 0)
    far = np.abs(x - 0.5) > 1.3 * 3.0 / 40 + 1e-9
    assert np.abs(on[far] - off[far]).max() < 1e-12


def test_conduction_leaves_a_contact_in_pressure_equilibrium_alone(cpu64):
    # Given the 2D 8:1 contact in pressure equilibrium at rest (u jumps 8x, p uniform, v = 0),
    cfg, st = _contact_at_rest(2, "energy", "riemann")
    off = _du(cfg, st)
    # When the conduction is on with the approach speed (0 at rest), Then du is what it is without it, to
    # round-off (1e-12 of pair terms ~ 10, as above): the contact stays sharp.
    on = _du(dataclasses.replace(cfg, conduction=1.0, conduction_speed="velocity"), st)
    assert np.abs(on - off).max() < 1e-12
    # With Price's pressure speed sqrt(|p_i - p_j| / rho) the pressure's round-off (|dp| <= 1e-12 p here, see
    # test_density.py) still conducts, at sqrt of it: below 1e-5 of the rate of the same contact with a 10 %
    # pressure step (the sqrt ratio is sqrt(1e-12 / 0.1) ~ 3e-6).
    cfg_p = dataclasses.replace(cfg, conduction=1.0, conduction_speed="pressure")
    leak = np.abs(_du(cfg_p, st) - off).max()
    step = np.where(st.x[:, 0] < 0.5, 1.1, 1.0)
    st_step = InitialState(x=st.x, v=st.v, m=st.m, rho=st.rho, p=st.p * step, h=st.h)
    ref = np.abs(_du(cfg_p, st_step) - _du(cfg, st_step)).max()
    print(f"pressure speed at the contact: {leak:.2e}, with a 10 % pressure step {ref:.2e}")
    assert leak < 1e-5 * ref


def test_bad_conduction_is_a_one_line_error():
    with pytest.raises(ConfigError, match="conduction must be a finite number >= 0"):
        SimConfig(conduction=-1.0)
    with pytest.raises(ConfigError, match="conduction_speed must be one of velocity, pressure"):
        SimConfig(conduction_speed="sound")
