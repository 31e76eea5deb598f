"""The Noh implosion (scenes/noh.py; problems.md §6): PySPH's set-up, the radial metrics on an exact state, open
boundaries (a particle that leaves the box stays in the state, counted, mass and energy conserved, the neighbour
sums the same as in a box that holds it), two steps through the CLI, and the scene's bad input."""
import json

import numpy as np
import pytest

from tisph.cli import main
from tisph.scene import SCENES_DIR, InitialState, load_scene

SCENE = load_scene(SCENES_DIR / "noh.py")
NOH = SCENE.module


def cli(capsys, *args):
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err


# ---------------------------------------------------------------- set-up and metrics (NumPy only)
def test_the_default_is_pysphs_set_up():
    cfg = SCENE.resolve([])
    init = SCENE.initial_state(cfg)
    assert (cfg.dim, cfg.n, cfg.t_end, cfg.walls, cfg.box_lo, cfg.box_hi) == (2, 100, 0.6, (False, False),
                                                                              (-1.0, -1.0), (1.0, 1.0))
    assert cfg.gamma == pytest.approx(5 / 3) and cfg.h_mode == "adaptive" and cfg.eta_h == 1.5
    x = np.asarray(init.x)
    # PySPH's mgrid[xmin + dx/2 : xmax : dx]: 100 cell centres per axis, symmetric, none at the origin
    np.testing.assert_allclose(np.unique(x[:, 0]), -0.99 + 0.02 * np.arange(100), atol=1e-14)
    np.testing.assert_array_equal(x[::-1], -x)
    r = np.hypot(x[:, 0], x[:, 1])
    np.testing.assert_allclose(init.v, -x / r[:, None], atol=1e-15)  # unit speed towards the origin
    assert np.allclose(init.m, 0.02 ** 2) and np.allclose(init.p, 1e-12) and np.allclose(init.h, 1.5 * 0.02)


def exact_state(cfg, t, n_side=400):
    """Particles of a fine lattice carrying the exact solution at t (volume dx^2 each)."""
    from tisph.lattice import cell_centred
    x, sp = cell_centred((-0.6, -0.6), (0.6, 0.6), (n_side, n_side))
    r = np.hypot(x[:, 0], x[:, 1])
    rho, vr, p = NOH.exact(cfg, r, t)
    v = vr[:, None] * x / r[:, None]
    return dict(x=x, v=v, rho=rho, p=p, m=rho * sp[0] * sp[1], t=t)


def test_error_norms_of_the_exact_solution():
    # Given the exact solution at t = 0.6 sampled on particles (n = 100 sets the shells: dr = 0.01),
    cfg = SCENE.resolve([])
    norms = SCENE.hook("error_norms")(cfg, exact_state(cfg, 0.6))
    # Then the centre holds 16, the L1 norms vanish, and the shock sits at t/3 to a shell width
    assert norms["rho_core"] == pytest.approx(16.0, rel=1e-12) and norms["rho_core_ratio"] == pytest.approx(1.0)
    assert norms["L1_rho"] < 1e-12 and norms["L1_p"] < 1e-12 and norms["L1_v"] < 1e-12
    assert norms["shock_radius_exact"] == pytest.approx(0.2)
    assert abs(norms["shock_radius"] - 0.2) < 0.01
    # (also along the lattice's axes and diagonals: an isotropic state has no anisotropy)
    assert abs(norms["shock_radius_axis_error"]) < 0.01 / 0.2 and abs(norms["shock_radius_diag_error"]) < 0.05
    # and a state 10 % too dense inside the shock has L1 = 1.6 x the volume share of the shocked disc (r < 0.4)
    st = exact_state(cfg, 0.6)
    r = np.hypot(st["x"][:, 0], st["x"][:, 1])
    st["rho"], st["m"] = (np.where(r <= 0.2, 1.1 * st[k], st[k]) for k in ("rho", "m"))  # same volumes
    share = ((r <= 0.2).sum()) / (r < 0.4).sum()
    assert SCENE.hook("error_norms")(cfg, st)["L1_rho"] == pytest.approx(1.6 * share, rel=1e-9)


# ---------------------------------------------------------------- open boundaries
def _outflow(n=12, box=1.0):
    """A warm square of n^2 particles on [-1, 1]^2 streaming outwards at unit speed, in an open box
    [-box, box]^2 (p = 1: pressure forces do work as it expands), at the scene's CFL 0.3 (the total energy is
    exact in time, physics.md §9a; before, the integrator's error was 4.5e-4 at CFL 0.3 over t ~ 0.8)."""
    cfg = SCENE.resolve([("n", n), ("p0", 1.0), ("t_end", 0.2)])
    import dataclasses
    cfg = dataclasses.replace(cfg, box_lo=(-box, -box), box_hi=(box, box))
    init = SCENE.initial_state(cfg)
    return cfg, InitialState(x=init.x, v=-init.v, m=init.m, rho=init.rho, p=init.p, h=init.h)


def test_a_particle_that_leaves_an_open_box_is_kept(cpu64):
    from tisph.core.simulation import Simulation
    # Given particles streaming out of an open box (no walls on either axis),
    cfg, init = _outflow()
    sim = Simulation(cfg, init, method="riemann")
    e0, m0 = sim.totals(), None
    for _ in range(30):
        sim.step(sim.dt)
    st = sim.state()
    out = np.any(np.abs(st["x"]) > 1.0, axis=1)
    # Then many have left [-1, 1]^2 (the failure check does not test an open axis), every one is still in the
    # state with its scene index, counted by the scene's `escaped` metric,
    assert out.sum() > 40 and np.abs(st["x"]).max() > 1.2
    assert len(st["m"]) == sim.n == len(init.m) and np.array_equal(np.sort(st["ident"]), np.arange(sim.n))
    assert SCENE.hook("error_norms")(cfg, st)["escaped"] == out.sum()
    # mass is exact and the total energy exact to round-off (no wall does work; physics.md §9a; bound 1e-12)
    e1 = sim.totals()
    assert e1["mass"] == e0["mass"]
    print(f"energy drift {abs(e1['energy'] / e0['energy'] - 1.0):.2e}")
    assert abs(e1["energy"] / e0["energy"] - 1.0) < 1e-12
    np.testing.assert_allclose(e1["momentum"], 0.0, atol=1e-12)
    # and the neighbour sums equal those of a box that holds every particle (the grid clamps the escaped
    # ones into its edge cells: exact, only slower): same densities to round-off
    cfg_big, init_big = _outflow(box=3.0)
    big = Simulation(cfg_big, init_big, method="riemann")
    for _ in range(30):
        big.step(big.dt)
    np.testing.assert_allclose(big.state()["rho"], st["rho"], rtol=1e-10)
    np.testing.assert_allclose(big.state()["x"], st["x"], rtol=0, atol=1e-10)


# ---------------------------------------------------------------- the CLI
def test_two_steps_through_the_cli(capsys, tmp_path):
    code, err = cli(capsys, SCENE.path, "--n", 16, "--max-steps", 2, "--quiet", "--renderer", "none",
                    "--out", tmp_path)
    assert code == 0, err
    rows = json.loads((tmp_path / "metrics.json").read_text())
    assert [r["method"] for r in rows] == list(NOH.CONFIG.methods)
    for r in rows:
        assert r["steps"] == 2 and r["failure"] == "" and np.isfinite(r["rho_core"]) and r["escaped"] == 0
    assert (tmp_path / "radial_profiles.png").stat().st_size > 0


@pytest.mark.parametrize("sets, words", [
    (["boundary=open", "walls=true,false"], ("axis x", "walls", "open boundary", "same axis")),
    (["boundary=walls", "walls=true,false"], ("axis y", "same axis")),
    (["geometry=conical"], ("geometry", "cylindrical", "spherical")),
    (["u0=-1"], ("u0", "> 0")),
    (["p0=-1e-3"], ("p0", ">= 0")),
])
def test_bad_input_is_one_line_exit_2(capsys, sets, words):
    code, err = cli(capsys, SCENE.path, "--quiet", "--set", *sets)
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    for w in words:
        assert w.lower() in lines[0].lower(), err


def test_walls_alone_decide_per_axis():
    cfg = SCENE.resolve([("walls", "true,false")])
    assert cfg.walls == (True, False)
    assert SCENE.resolve([("boundary", "walls")]).walls == (True, True)
    assert SCENE.resolve([("geometry", "spherical")]).walls == (False, False, False)
