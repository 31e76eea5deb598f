"""Gresho-Chan vortex (scenes/gresho.py): the exact state is in equilibrium and has zero error; a few steps on
ti.cpu f64 conserve mass and momentum and keep the vortex's point and quarter-turn symmetry; the order study's
bookkeeping (tisph.studies.gresho_order) fits known orders."""
import numpy as np
import pytest

from tisph.scene import SCENES_DIR, load_scene

SCENE = load_scene(SCENES_DIR / "gresho.py")
GRESHO = SCENE.module


def _cfg(n, *sets):
    return SCENE.resolve([("n", n), *sets])


# ---------------------------------------------------------------- the exact solution (no SPH)
def test_pressure_balances_the_centrifugal_force():
    """p(r) - p(0) = int_0^r rho v_phi^2 / r' dr' (rho = 1), by 16-point Gauss-Legendre on panels that end at
    the kinks r = 0.2, 0.4 (the integrand is smooth on each), and dp/dr by central differences away from them."""
    x, w = np.polynomial.legendre.leggauss(16)
    r = np.linspace(0.0, 0.7, 141)[1:]
    integral = []
    for b in r:
        edges = np.unique(np.clip([0.0, 0.2, 0.4, b], 0.0, b))
        total = 0.0
        for lo, hi in zip(edges[:-1], edges[1:]):
            for a0, a1 in zip(np.linspace(lo, hi, 9)[:-1], np.linspace(lo, hi, 9)[1:]):
                s = 0.5 * (a0 + a1) + 0.5 * (a1 - a0) * x
                total += 0.5 * (a1 - a0) * np.sum(w * GRESHO.v_phi(s) ** 2 / s)
        integral.append(total)
    np.testing.assert_allclose(GRESHO.pressure(r) - GRESHO.pressure(0.0), integral, rtol=0, atol=1e-12)
    smooth = (np.abs(r - 0.2) > 1e-3) & (np.abs(r - 0.4) > 1e-3)
    d = 1e-6
    dpdr = (GRESHO.pressure(r + d) - GRESHO.pressure(r - d)) / (2 * d)
    np.testing.assert_allclose(dpdr[smooth], (GRESHO.v_phi(r) ** 2 / r)[smooth], atol=1e-7)
    assert GRESHO.pressure(0.4) == pytest.approx(3 + 4 * np.log(2), rel=1e-15)


@pytest.mark.parametrize("n", [16, 17, 64])
def test_initial_state_is_the_exact_solution(n):
    cfg = _cfg(n)
    init = SCENE.initial_state(cfg)
    assert len(init.m) == n * n and np.allclose(init.rho, 1.0) and np.allclose(init.m, 1.0 / n ** 2)
    r = np.hypot(init.x[:, 0], init.x[:, 1])
    np.testing.assert_array_equal(init.p, GRESHO.pressure(r))
    norms = SCENE.hook("error_norms")(cfg, dict(x=init.x, v=init.v, m=init.m, p=init.p))
    assert norms["L1_vphi"] < 1e-15 and norms["Linf_vphi"] < 1e-14 and norms["L1_vr"] < 1e-15
    assert norms["L1_p"] == 0.0
    # the lattice is symmetric under the quarter turn and the point reflection, partners by index
    partner = GRESHO.quarter_turn_partner(n)
    np.testing.assert_array_equal(init.x[partner], np.stack([-init.x[:, 1], init.x[:, 0]], axis=1))
    np.testing.assert_array_equal(init.x[::-1], -init.x)
    state = dict(x=init.x, v=init.v, m=init.m, p=init.p, rho=init.rho)
    assert GRESHO.symmetry_error(state) == 0.0
    assert cfg.box_lo == (-0.5, -0.5) and cfg.walls == (True, True) and cfg.gamma == pytest.approx(5 / 3)


def test_error_norms_see_a_perturbation():
    cfg = _cfg(16)
    init = SCENE.initial_state(cfg)
    v = init.v * 1.1  # 10 % faster everywhere: L1 = 0.1 mean |v_phi| over r < 0.5
    r = np.hypot(init.x[:, 0], init.x[:, 1])
    norms = SCENE.hook("error_norms")(cfg, dict(x=init.x, v=v, m=init.m))
    assert norms["L1_vphi"] == pytest.approx(0.1 * GRESHO.v_phi(r)[r < 0.5].mean(), rel=1e-12)
    assert norms["L1_vphi_kinks"] + norms["L1_vphi_smooth"] == pytest.approx(norms["L1_vphi"], rel=1e-14)


def test_error_norms_split_the_kinks_from_the_smooth_profile():
    """A perturbation only within KINK_BAND of r = 0.2 and 0.4 shows in L1_vphi_kinks alone, one only outside
    them in L1_vphi_smooth alone; the shares add up to L1_vphi."""
    cfg = _cfg(64)
    init = SCENE.initial_state(cfg)
    r = np.hypot(init.x[:, 0], init.x[:, 1])
    near = (np.abs(r - 0.2) < GRESHO.KINK_BAND) | (np.abs(r - 0.4) < GRESHO.KINK_BAND)
    assert 0 < near.sum() < (r < 0.5).sum()
    for where, key, other in ((near, "L1_vphi_kinks", "L1_vphi_smooth"), (~near, "L1_vphi_smooth", "L1_vphi_kinks")):
        v = np.where(where[:, None], 1.1 * init.v, init.v)
        norms = SCENE.hook("error_norms")(cfg, dict(x=init.x, v=v, m=init.m))
        expect = 0.1 * GRESHO.v_phi(r)[(r < 0.5) & where].sum() / (r < 0.5).sum()
        assert norms[key] == pytest.approx(expect, rel=1e-12) and norms[other] < 1e-15
        assert norms[key] + norms[other] == pytest.approx(norms["L1_vphi"], rel=1e-14)


def test_error_norms_split_the_profile_from_the_scatter():
    """A velocity error that is a function of r only is all profile (L1_vphi_mean = L1_vphi, no scatter); one
    that alternates in sign from particle to particle within each ring (an even count of each sign) has a ring
    mean of 0: all scatter."""
    cfg = _cfg(64)
    init = SCENE.initial_state(cfg)
    r = np.hypot(init.x[:, 0], init.x[:, 1])
    tangent = np.stack([-init.x[:, 1], init.x[:, 0]], axis=1) / np.where(r > 0, r, 1.0)[:, None]
    norms = SCENE.hook("error_norms")(cfg, dict(x=init.x, v=init.v + 0.01 * tangent, m=init.m))  # v_phi + 0.01
    assert norms["L1_vphi"] == pytest.approx(0.01, rel=1e-9) and norms["L1_vphi_mean"] == pytest.approx(0.01, rel=1e-9)
    assert norms["L1_vphi_scatter"] < 1e-12
    disc = np.flatnonzero(r < 0.5)
    ring = np.floor(r[disc] * 64).astype(int)
    sign = np.zeros(len(r))
    for b in np.unique(ring):  # +, -, +, - ... within each ring, the last one left at 0 if the count is odd
        idx = disc[ring == b]
        k = len(idx) - len(idx) % 2
        sign[idx[:k]] = np.where(np.arange(k) % 2 == 0, 1.0, -1.0)
    norms = SCENE.hook("error_norms")(cfg, dict(x=init.x, v=init.v + 0.01 * sign[:, None] * tangent, m=init.m))
    assert norms["L1_vphi_mean"] < 1e-15
    assert norms["L1_vphi_scatter"] == pytest.approx(norms["L1_vphi"], rel=1e-12)
    assert norms["L1_vphi"] == pytest.approx(0.01 * np.abs(sign[disc]).mean(), rel=1e-9)


# ---------------------------------------------------------------- a few SPH steps
@pytest.mark.parametrize("method", list(GRESHO.CONFIG.methods))
def test_few_steps_conserve_and_stay_symmetric(cpu64, method):
    from tisph.core.simulation import Simulation
    cfg = _cfg(16)
    init = SCENE.initial_state(cfg)
    sim = Simulation(cfg, init, method=method)
    t0 = sim.totals()
    for _ in range(6):
        sim.step(sim.dt)
    t1, st = sim.totals(), sim.state()
    assert t1["mass"] == t0["mass"]
    scale = float(np.sum(init.m * np.linalg.norm(init.v, axis=1)))
    assert np.abs(t1["momentum"]).max() < 1e-14 * scale  # the wall forces cancel by symmetry
    assert abs(t1["energy"] - t0["energy"]) < 1e-5 * t0["energy"]
    # point symmetry: the particle at -x (index N-1-i) has velocity -v, to round-off
    assert np.abs(st["x"][::-1] + st["x"]).max() < 1e-10
    assert np.abs(st["v"][::-1] + st["v"]).max() < 1e-10
    assert GRESHO.symmetry_error(st) < 1e-10
    assert sim.wall_crossings == 0
    norms = SCENE.hook("error_norms")(cfg, st)
    assert 0 < norms["L1_vphi"] < 0.05 and np.isfinite(list(norms.values())).all()


# ---------------------------------------------------------------- the order study's bookkeeping
def test_study_fits_the_order_and_writes_the_table():
    from tisph.studies.gresho_order import orders, table
    rows = [dict(method=m, n=n, N=n * n, status="completed", steps=10 * n, wall_s=1.0, particle_steps_per_s=1e6,
                 L1_vphi=3.0 * n ** -p, Linf_vphi=1.0, L1_vr=0.1, energy_drift=1e-9,
                 L1_vphi_smooth=2.0 * n ** -(p + 0.5), L1_vphi_kinks=3.0 * n ** -p - 2.0 * n ** -(p + 0.5))
            for m, p in (("classic", 0.5), ("riemann", 1.5)) for n in (32, 64, 128)]
    rows.append(dict(method="riemann", n=256, status="failed", failure="run failed at step 3"))
    fits = orders(rows)
    assert fits["classic"]["fitted"] == pytest.approx(0.5) and fits["riemann"]["fitted"] == pytest.approx(1.5)
    assert fits["riemann"]["n"] == [32, 64, 128] and fits["riemann"]["local"] == pytest.approx([1.5, 1.5])
    shares = {k: orders(rows, k) for k in ("L1_vphi_smooth", "L1_vphi_kinks")}
    assert shares["L1_vphi_smooth"]["riemann"]["fitted"] == pytest.approx(2.0)
    md = table(rows, fits, "# test", shares)
    kinks = f"{shares['L1_vphi_kinks']['riemann']['fitted']:.2f}"
    assert f"| riemann | 1.50 | 2.00 | {kinks} | — | — | 32–128 (3 points) |" in md
    assert "failed: run failed at step 3" in md
    assert "| riemann | 1.50 | — | — | — | — | 32–128 (3 points) |" in table(rows, fits, "# without the shares")


def test_study_runs_end_to_end(tmp_path, capsys):
    """Two tiny runs, each in its own worker process: results.json, results.md and the printed table."""
    import json
    from tisph.studies.gresho_order import main
    assert main(["--n", "8", "12", "--methods", "riemann", "--t-end", "0.01", "--out", str(tmp_path)]) == 0
    res = json.loads((tmp_path / "results.json").read_text())
    assert [(r["method"], r["n"], r["status"]) for r in res["runs"]] == [("riemann", 8, "completed"),
                                                                        ("riemann", 12, "completed")]
    assert all(r["L1_vphi"] > 0 and r["steps"] > 0 and r["backend"] == "cpu" for r in res["runs"])
    assert res["orders"]["riemann"]["fitted"] is not None
    assert "| riemann | 12 | 144 |" in (tmp_path / "results.md").read_text()
    assert "fitted order" in capsys.readouterr().out


def test_study_side_by_side_gives_the_same_rows(tmp_path, capsys):
    """--jobs 2: the same runs at once, one process each (isolated.launch_all), the same results in task order."""
    import json
    from tisph.studies.gresho_order import main
    args = ["--n", "8", "12", "--methods", "riemann", "classic", "--t-end", "0.01"]
    assert main(args + ["--out", str(tmp_path / "one")]) == 0
    assert main(args + ["--jobs", "2", "--out", str(tmp_path / "two")]) == 0
    one, two = (json.loads((tmp_path / k / "results.json").read_text())["runs"] for k in ("one", "two"))
    assert [(r["method"], r["n"]) for r in two] == [("riemann", 8), ("riemann", 12), ("classic", 8), ("classic", 12)]
    for a, b in zip(one, two):  # each run's numbers do not depend on what runs beside it, nor on its threads
        assert (a["L1_vphi"], a["steps"]) == (b["L1_vphi"], b["steps"]) and (a["jobs"], b["jobs"]) == (1, 2)
