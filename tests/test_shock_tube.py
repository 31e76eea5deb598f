"""The Monaghan & Gingold shock tube against its exact solution (problems.md §1; the paper's §4.1)."""
import numpy as np
import pytest

from tisph.analysis.metrics import contact_blip, l1_error
from tisph.scene import SCENES_DIR, load_scene

SCENES = str(SCENES_DIR)
from tisph.core.simulation import Simulation

SCENE = load_scene(SCENES_DIR / "shock_tube.py")


def run(method, **overrides):
    cfg = SCENE.resolve(list(overrides.items()))
    sim = Simulation(cfg, SCENE.initial_state(cfg), method=method)
    e0 = sim.totals()
    sim.run(0.2)
    return cfg, sim, e0


@pytest.fixture(scope="module")
def tube(cpu64):
    return {m: run(m) for m in ("classic", "riemann")}


def _errors(cfg, sim):
    st = sim.state()
    x = st["x"][:, 0]
    rho_e, v_e, p_e = SCENE.hook("exact")(cfg, x, sim.t)
    ex = SCENE.hook("exact_solver")(cfg)
    blip = contact_blip(x, st["p"], st["h"], ex.wave_positions(sim.t)["contact"], ex.p_star)
    return l1_error(x, st["rho"], rho_e, SCENE.hook("L1_WINDOW")), blip


def test_l1_density_and_contact_blip(tube):
    # Given the default tube (1000 equal-mass particles, Gaussian, adaptive h), When run to t = 0.2,
    res = {m: _errors(*tube[m][:2]) for m in tube}
    for m, (l1, blip) in res.items():
        print(f"{m}: L1(rho) = {l1:.4f}, contact blip = {blip[0]:+.4f} / {blip[1]:+.4f}")
    # Then L1(rho) over -0.4 < x < 0.4 is below 0.02 for both (the bound; about ten times the
    # 1000-particle SPH errors reported for this tube, which are dominated by the smeared shock and contact),
    assert res["classic"][0] < 0.02 and res["riemann"][0] < 0.02
    # and the Riemann method's contact pressure blip is less than half that of classic (the paper's finding)
    blip = {m: max(abs(b) for b in res[m][1]) for m in res}
    assert blip["riemann"] < 0.5 * blip["classic"]


def test_conservation_in_the_closed_tube(tube):
    # Given the walled tube (no flux through the walls before the waves reach them),
    for m, (cfg, sim, e0) in tube.items():
        e1 = sim.totals()
        # Then mass is exact (particles carry it); the walls push with the undisturbed pressures until the
        # waves arrive, so the momentum gained is (p_L - p_R) t (the ghost-wall force is an SPH estimate of
        # the wall pressure: measured 2e-4 relative, bound 1e-3),
        assert e1["mass"] == e0["mass"]
        expected = (1.0 - 0.1795) * sim.t
        assert abs(e1["momentum"][0] - expected) < 1e-3 * expected
        # and total energy is exact to round-off (walls at rest do no work; pairwise exchange of total energy
        # and the energy-exact kicks, physics.md §9a; the kick without it drifted ~5e-7 at CFL 0.3): bound 1e-12
        print(f"{m}: energy drift {abs(e1['energy'] - e0['energy']) / e0['energy']:.2e}")
        assert abs(e1["energy"] - e0["energy"]) / e0["energy"] < 1e-12


@pytest.mark.parametrize("layout,n_left,m", [("equal_mass", 800, 0.00075), ("equal_spacing", 500, 0.0012),
                                             ("liu400", 320, 0.001875)])
def test_layouts(layout, n_left, m):
    # Given each reading of the paper's set-up, Then the particle counts and masses are those of problems.md §1
    cfg = SCENE.resolve([("layout", layout)])
    st = SCENE.initial_state(cfg)
    x = st.x[:, 0]
    assert (x <= 0).sum() == n_left
    assert np.isclose(st.m[x <= 0][0], m, rtol=1e-12)
    assert np.isclose((st.m * (x <= 0)).sum(), 0.6, rtol=1e-12)  # left mass = rho_L * 0.6
    assert np.isclose((st.m * (x > 0)).sum(), 0.15, rtol=1e-12)  # right mass = rho_R * 0.6
