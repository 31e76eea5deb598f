"""The density estimate (tisph/physics/density.py): eq. (1) and its energy-weighted form."""
import dataclasses

import numpy as np
import pytest

from tisph.config import SimConfig
from tisph.core.simulation import Simulation
from tisph.errors import ConfigError
from tisph.lattice import cell_centred
from tisph.physics.eos import IdealGas
from tisph.scene import InitialState
from support import random_box_state


def _contact_at_rest(dim, density, method, n_side=24, gamma=1.4):
    """A walled unit box on a cell-centred lattice, split at x_0 = 0.5 into two gases of density 1 and 0.125
    (masses 8:1 on the same spacing, like the implosion's) at one pressure p = 1 and at rest: a contact in
    pressure equilibrium, a stationary solution of the Euler equations."""
    x, spacing = cell_centred((0.0,) * dim, (1.0,) * dim, n_side)
    vol = float(np.prod(spacing))
    rho = np.where(x[:, 0] < 0.5, 1.0, 0.125)
    cfg = SimConfig(dim=dim, box_lo=(0.0,) * dim, box_hi=(1.0,) * dim, walls=(True,) * dim, gamma=gamma,
                    kernel="gaussian-tc", method=method, density=density, n=n_side, cfl=0.3)
    st = InitialState(x=x, v=np.zeros_like(x), m=rho * vol, rho=rho, p=np.ones(len(x)),
                      h=np.full(len(x), 1.3 * spacing[0]))
    return cfg, st


@pytest.mark.parametrize("dim", [1, 2])
def test_energy_density_is_exact_at_a_contact_in_pressure_equilibrium(cpu64, dim):
    # Given a contact in pressure equilibrium (8:1 masses on one lattice, uniform p, walls by mirror ghosts),
    cfg, st = _contact_at_rest(dim, "energy", "riemann", n_side=40 if dim == 1 else 24)
    sim = Simulation(cfg, st)
    s = sim.state()
    # When the energy-weighted density pass runs, Then the pressure is uniform to round-off: it is the kernel
    # sum of (gamma - 1) m_j u_j = p V_j over a lattice whose ghosts complete it at the walls, i.e. p times
    # the lattice's own sum of V W (the same at every particle: 1e-12 allows the exact sums' unit of 2^-48
    # of the largest term and the f64 rounding of ~50 terms),
    assert np.ptp(s["p"]) / s["p"].mean() < 1e-12
    # and the density jumps sharply at the contact: each particle's rho is m_i / V with the same V for all,
    # so rho_i / rho_j = m_i / m_j = 8 across it, to round-off,
    ratio = s["rho"] / (st.m / st.m.min())
    assert np.ptp(ratio) / ratio.mean() < 1e-12
    # while eq. (1) smooths the jump over the kernel: the particles next to the contact are off by > 10 %.
    cfg_m, _ = _contact_at_rest(dim, "mass", "riemann", n_side=40 if dim == 1 else 24)
    rho_m = Simulation(cfg_m, st).state()["rho"]
    ratio_m = rho_m / (st.m / st.m.min())
    assert np.ptp(ratio_m) / ratio_m.mean() > 0.1


@pytest.mark.parametrize("method", ["riemann", "riemann-muscl"])
def test_contact_in_pressure_equilibrium_stays_at_rest(cpu64, method):
    # Given the 2D contact in pressure equilibrium with the energy-weighted density,
    cfg, st = _contact_at_rest(2, "energy", method)
    sim = Simulation(cfg, st)
    # When it runs 30 steps,
    for _ in range(30):
        sim.step(sim.dt)
    # Then it stays at rest to round-off: the Riemann methods' force is 2 p* V_i V_j grad W (p* = p, the
    # volumes V equal on the lattice, so the lattice sum of grad W cancels; u* = 0), sound speed ~1.2-3.3, so
    # 1e-12 of it is round-off,
    v = np.abs(sim.state()["v"]).max()
    print(f"{method}: max |v| after 30 steps: {v:.2e}")
    assert v < 1e-12
    # while with eq. (1) the smoothed density gives each side of the contact a wrong pressure and the
    # contact starts to move (the test can see it): measured 0.28 (riemann) and 0.31 (riemann-muscl).
    cfg_m, _ = _contact_at_rest(2, "mass", method)
    sim_m = Simulation(cfg_m, st)
    for _ in range(30):
        sim_m.step(sim_m.dt)
    assert np.abs(sim_m.state()["v"]).max() > 1e-4


def test_energy_density_equals_eq1_for_uniform_u(cpu64):
    # Given random particles with one u everywhere (p / rho the same for all),
    cfg, st = random_box_state(2, 12, seed=3, h_spread=0.3)
    st = InitialState(x=st.x, v=st.v, m=st.m, rho=st.rho, p=0.7 * st.rho, h=st.h)
    rho_m = Simulation(cfg, st).state()["rho"]
    rho_e = Simulation(dataclasses.replace(cfg, density="energy"), st).state()["rho"]
    # Then the energy-weighted density sum_j m_j u W / u equals eq. (1) to round-off.
    assert np.abs(rho_e - rho_m).max() / rho_m.max() < 1e-13


def test_conservation_rates_with_energy_density(cpu64):
    # Given random particles (every state varying) and the energy-weighted density, When the force pass runs,
    # Then momentum and total energy rates are 0 to round-off as with eq. (1): the pair terms read rho only
    # through the volumes, and stay antisymmetric for any density (1e-13 as in test_methods.py).
    from test_methods import _rates
    for method in ("classic", "riemann", "riemann-muscl"):
        cfg, st = random_box_state(2, 16, seed=12, h_spread=0.3, method=method)
        mom, energy = _rates(Simulation(dataclasses.replace(cfg, density="energy"), st))
        assert mom < 1e-13 and energy < 1e-13, method


def test_bad_density_name_and_cold_gas_are_one_line_errors():
    with pytest.raises(ConfigError, match="density must be one of mass, energy"):
        SimConfig(density="volume")
    cfg, st = _contact_at_rest(1, "energy", "riemann")
    cold = InitialState(x=st.x, v=st.v, m=st.m, rho=st.rho, p=np.where(st.x[:, 0] < 0.5, 1.0, 0.0), h=st.h)
    with pytest.raises(ConfigError, match=r"u = 0.0 \(must be > 0 for the energy-weighted density"):
        cold.validated(cfg, IdealGas(cfg.gamma))
