"""Stability where methods fail (issue 6; problems.md §3, physics.md §7 and §10): the 1D presets of
scenes/riemann_1d.py, the negative acoustic star pressure of the 123 problem, and `python -m tisph.studies.stability`."""
import json
import subprocess
import sys

import numpy as np
import pytest

from tisph.scene import SCENES_DIR, load_scene
from tisph.studies.stability import run_one

SCENE = load_scene(SCENES_DIR / "riemann_1d.py")
PROBLEMS = ("sod", "123", "strong-shock", "wc-blast")
N = 100  # particles in [0, 1]: the smallest resolution that still has a post-shock plateau in sod (11 right)
T_JUMP = 0.01  # an early time at which the particles next to the 123 jump are examined


@pytest.fixture(scope="module")
def riemann_runs(cpu64):
    return {p: run_one(p, "riemann", n=N, keep=(T_JUMP,) if p == "123" else ()) for p in PROBLEMS}


@pytest.mark.parametrize("problem", PROBLEMS)
def test_riemann_completes_with_a_positive_state(riemann_runs, problem):
    # Given each preset at n = 100 with `riemann` (split p*, physics.md §5) and adaptive h,
    row, _ = riemann_runs[problem]
    print(f"{problem}: min rho {row['min_rho']:.3g}, min p {row['min_p']:.3g}, min u {row['min_u']:.3g}, "
          f"energy drift {row['energy_drift']:.1e}, {row['steps']} steps")
    # When it runs to the preset's end time, Then it completes (no failure of physics.md §10) and rho, p and u
    # stay positive over every step of the run (the minima are taken after each step), with no NaN,
    assert row["status"] == "completed" and row["t_reached"] == row["t_end"]
    assert row["min_rho"] > 0 and row["min_p"] > 0 and row["min_u"] > 0 and row["nan_count"] == 0
    # the pressure never undershoots the smallest exact pressure by more than 10 % (the exact minimum is the
    # initial low state in sod, strong-shock and wc-blast, the near-vacuum centre in 123; measured at n = 100
    # and 400: 5.6 % below in sod, 1-3 % in strong-shock and wc-blast, in a start-up dip of the low-pressure
    # particles next to the jump at t ~ 3e-4 in sod and 9e-4 in strong-shock; far above it in 123),
    p_exact_min = dict(sod=0.1, strong_shock=0.01, wc_blast=0.01).get(problem.replace("-", "_"), 0.00189)
    assert row["min_p"] > 0.9 * p_exact_min
    # and total energy is exact to round-off (walls at rest do no work; physics.md §9a: the kicks without it
    # drifted up to 2e-5 here; bound 1e-12)
    assert row["energy_drift"] < 1e-12


def acoustic_star_pressure_across(cfg, st, x0):
    """Spec §4 p* for every pair (i left of x0, j right of x0) inside the support 3 hbar, with e from i to j
    (+x), so u_L = v_i, u_R = v_j; h = eta_h m/rho as the scene's initial h."""
    x, v = st.x[:, 0], st.v[:, 0]
    p, rho = st.p, st.rho
    h = cfg.eta_h * st.m / rho
    z = rho * np.sqrt(cfg.gamma * p / rho)
    i, j = np.nonzero((x[:, None] < x0) & (x[None, :] > x0)
                      & (np.abs(x[:, None] - x[None, :]) < 3.0 * 0.5 * (h[:, None] + h[None, :])))
    return (z[j] * p[i] + z[i] * p[j] + z[i] * z[j] * (v[i] - v[j])) / (z[i] + z[j])


def test_acoustic_star_pressure_is_negative_on_123_and_heats_the_jump(riemann_runs):
    # Given the 123 initial state (1, -2, 0.4) | (1, 2, 0.4), the unsplit acoustic p* of physics.md §7 for
    # every pair across x0 = 0.5 is p - 2 Z with Z = sqrt(gamma p rho) = 0.748: -1.097 < 0 (physics.md §7)
    cfg = SCENE.resolve([("problem", "123"), ("n", N)])
    p_star = acoustic_star_pressure_across(cfg, SCENE.initial_state(cfg), 0.5)
    assert p_star.size >= 9  # each side has the 4-5 neighbours of a 3h support (h = 1.5 dx)
    assert np.allclose(p_star, 0.4 - 2.0 * np.sqrt(1.4 * 0.4), rtol=1e-12)
    # When riemann-acoustic runs the 123 problem to t = 0.15,
    row, extra = run_one("123", "riemann-acoustic", n=N, keep=(T_JUMP,))
    print(f"riemann-acoustic on 123: {row['status']}, min p {row['min_p']:.3g}, min u {row['min_u']:.3g}, "
          f"L1 rho {row['L1_rho']:.4f}")
    # Then it does not fail: p* is a pair quantity, and the particle pressures (gamma - 1) rho u that the
    # failure check reads stay positive (measured min p 0.055 at n = 100, 0.029 at n = 200; also at n = 400),
    assert row["status"] == "completed" and row["min_p"] > 0 and row["min_u"] > 0
    # but the negative p* is a tension between separating particles: its work -p* dV heats the particles at
    # the jump, whose u rises above the initial 1.0 (measured 1.48 at n = 100 and 1.49 at n = 200 by
    # t = 0.01) where the exact expansion cools (u = 0.217 at the centre) and `riemann` (p* = p*_a > 0 for
    # separating pairs) cools them (measured 0.84); bounds 1.3 and 1.0
    start = SCENE.initial_state(cfg).x[:, 0]
    at_jump = np.argsort(np.abs(start - 0.5))[:2]  # the two particles that start next to x0 (states by index)

    def u_at_jump(extra):
        return extra["states"][T_JUMP]["u"][at_jump].min()
    assert u_at_jump(extra) > 1.3
    assert u_at_jump(riemann_runs["123"][1]) < 1.0
    # and the too-hot centre costs accuracy: L1(rho) is larger than riemann's (measured 0.054 vs 0.022)
    assert row["L1_rho"] > riemann_runs["123"][0]["L1_rho"]


def test_stability_command_end_to_end(tmp_path):
    # Given the stability command on tiny resolutions: strong-shock (classic fails at step 1 there: its
    # symmetric energy equation cools the cold particle next to the 1e5 pressure jump below u = 0) and 123
    # with constant and adaptive h,
    res = subprocess.run([sys.executable, "-m", "tisph.studies.stability", "--problems", "strong-shock", "123",
                          "--methods", "classic", "riemann", "--n", "60", "--out", str(tmp_path), "--quiet"],
                         capture_output=True, text=True, timeout=600)
    # Then it exits 0 although one run failed, and writes the table (Markdown, CSV, JSON) and the charts,
    assert res.returncode == 0, res.stderr
    for name in ("stability.md", "stability.csv", "stability.json", "stability.png", "h_mode_123.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    rows = {(r["problem"], r["h_mode"], r["method"]): r for r in json.loads((tmp_path / "stability.json")
                                                                           .read_text())["rows"]}
    assert len(rows) == 6 and "| strong-shock | adaptive | classic | failed t =" in \
        (tmp_path / "stability.md").read_text()
    # the failed run names step, time, particle and field (u < 0 at step 1, as measured), the others complete,
    fail = rows[("strong-shock", "adaptive", "classic")]["failure"]
    assert fail["step"] == 1 and fail["field"] == "u" and fail["value"] < 0 and fail["particle"] >= 0
    assert all(r["status"] == "completed" for k, r in rows.items() if k != ("strong-shock", "adaptive", "classic"))
    # and with constant h the 123 density cannot fall below a particle's own kernel contribution
    # m W(0, h) = rho0 / (eta_h sqrt(pi)) = 0.376 (Gaussian, h = 1.5 dx): the gas stops expanding there and
    # a void opens (measured min rho = 0.376 at n = 60, 100, 400), while adaptive h follows the expansion
    # well below that floor (measured 0.53 of it at n = 60, 0.31 at n = 100; bound 0.75)
    floor = 1.0 / (1.5 * np.sqrt(np.pi))
    for m in ("classic", "riemann"):
        assert abs(rows[("123", "constant", m)]["min_rho"] - floor) < 0.01 * floor
        assert rows[("123", "adaptive", m)]["min_rho"] < 0.75 * floor


def test_radial_problems_in_the_sweep(cpu64):
    # Given the radial problems at tiny sizes: Noh (open boundary) and the 2D Sedov blast,
    from tisph.studies.stability import sweep
    rows, extras = sweep(["noh", "sedov"], ["classic", "riemann"], n=0, n_2d=0, t_end_2d=0, frames_2d=0,
                         n_radial=dict(noh=16, sedov=24), log=lambda *a: None)
    rows = {(r["problem"], r["method"]): r for r in rows}
    # Then Noh completes with both methods to t = 0.6, riemann with the scene's metrics and less wall heating
    # than classic at this coarse 16^2 (centre density with the scene's conduction: riemann 9.26, classic 6.93,
    # exact 16; without it riemann 8.25, classic 5.6; with Z = rho c,
    # `impedance=acoustic`, riemann had 14.5 here: the two-shock impedance dissipates in the smooth cold
    # convergence ahead of the shock, as a quadratic viscosity does, docs/physics.md §4a), no particle lost,
    noh_c, noh_r = rows[("noh", "classic")], rows[("noh", "riemann")]
    assert noh_c["status"] == noh_r["status"] == "completed" and noh_r["t_reached"] == 0.6
    assert noh_r["rho_core"] > noh_c["rho_core"] and noh_c["rho_core"] < 0.5 * 16 and noh_r["escaped"] == 0
    # and on Sedov classic fails at step 1 (u < 0 on a cold particle next to the deposit: the 1D strong-shock
    # failure), with its failure time recorded and no metrics, while riemann completes with them
    fail = rows[("sedov", "classic")]
    assert fail["status"] == "failed" and fail["failure"]["step"] == 1 and fail["failure"]["field"] == "u"
    assert 0 < fail["t_reached"] < 1e-2 and "shock_radius" not in fail
    sed = rows[("sedov", "riemann")]
    assert sed["status"] == "completed" and abs(sed["shock_radius_error"]) < 0.2 and sed["energy_drift"] < 1e-3


def test_state_summary_matches_the_numpy_minima_and_totals(cpu64):
    # Given a walled random 2D state stepped a few times (particles re-sorted into cell order) with one
    # particle's u set to NaN (the tracker skips non-finite values, as Tracker.observe does),
    from support import random_box_state
    from tisph.core.simulation import Simulation
    from tisph.core.summary import StateSummary
    cfg, state = random_box_state(2, 12, seed=2, walls=True)
    sim = Simulation(cfg, state)
    for _ in range(3):
        sim.step(sim.dt)
    rho_u = sim.reals.to_numpy(("rho", "u"))
    # When the one-launch summary (core/summary.py) is taken, before and after the NaN,
    summary = StateSummary(sim.reals, sim.eos)
    rho, p, u, energy = summary()
    # Then its minima of the stored rho and u are the NumPy minima exactly, p = (gamma - 1) rho u to one
    # rounding (fast-math may order the two products differently), and its energy is Simulation.totals' to
    # round-off (both sum the same per-particle energies pairwise in scene order; only a fused multiply-add
    # in |v|^2 may differ, by one rounding of each term)
    assert rho == rho_u["rho"].min() and u == rho_u["u"].min()
    p_np = sim.eos.pressure_np(rho_u["rho"], rho_u["u"]).min()
    assert abs(p - p_np) <= 4e-16 * p_np
    assert abs(energy - sim.totals()["energy"]) <= 1e-15 * abs(energy)
    bad = rho_u["u"].copy()
    bad[5] = np.nan
    sim.reals.u.from_numpy(bad)
    rho2, p2, u2, _ = summary()
    finite = np.delete(bad, 5)
    assert u2 == finite.min() and rho2 == rho


def test_the_sweep_runs_exact_sums_with_ieee_arithmetic(tmp_path):
    # Given the stability command with a 1D problem (float sums, fast-math) and then the implosion (exact sums),
    res = subprocess.run([sys.executable, "-m", "tisph.studies.stability", "--problems", "sod", "implosion",
                          "--methods", "riemann-muscl", "--n", "100", "--n-2d", "41", "--t-end-2d", "0.3",
                          "--frames-2d", "6", "--keep-2d", "--out", str(tmp_path), "--quiet"],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    rows = {r["problem"]: r for r in json.loads((tmp_path / "stability.json").read_text())["rows"]}
    # Then the implosion keeps its x <-> y mirror symmetry bit for bit, as in the CLI: the sweep restarts Taichi
    # with fast-math off for the exact sums (with the sweep's fast-math the error was 2.9e-14 at t = 0.3, n = 41:
    # contracted products are not symmetric in their operands, core/sums.py).
    assert rows["implosion"]["status"] == "completed" and rows["implosion"]["symmetry_max"] == 0.0
