"""The sealed-box implosion (problems.md §2): symmetry, quarter = full box, early-time exactness,
conservation, restart, and the CLI outputs."""
import json
import subprocess
import sys

import numpy as np
import pytest

from tisph.analysis.metrics import l1_error
from tisph.scene import SCENES_DIR, load_scene

SCENES = str(SCENES_DIR)
from tisph.core.simulation import Simulation

SCENE = load_scene(SCENES_DIR / "implosion.py")


def make(n, method="riemann", **opts):
    cfg = SCENE.resolve([("n", n)] + list(opts.items()))
    return cfg, Simulation(cfg, SCENE.initial_state(cfg), method=method)


@pytest.mark.parametrize("method,h_mode", [("classic", "constant"), ("riemann", "constant"), ("riemann", "adaptive")])
def test_symmetry_about_the_diagonal(cpu64, method, h_mode):
    # Given the quarter box on a lattice symmetric under x <-> y, with the scene's exact (order-independent)
    # sums, in this module's runtime (fast-math on, so a*a + b*b may be contracted to an fma, not symmetric),
    # with constant h (the scene's) or adaptive h (each particle's h from its own density, the neighbour
    # search's reach per cell: issue 11 asks it to keep the symmetry as constant h does),
    # When it runs 200 steps (past the shock's reflection at the corner, t ~ 0.1 at n = 41),
    cfg, sim = make(41, method, h_mode=h_mode)
    assert cfg.sums == "exact" and cfg.h_mode == h_mode
    while sim.steps < 200:
        sim.step(sim.dt)
    # Then p and rho stay mirror-symmetric to 1e-12 of their maximum (only the contractions' round-off
    # separates a particle from its mirror; the bitwise case is test_symmetry_is_bitwise_with_ieee_arithmetic)
    err = SCENE.hook("symmetry_error")(sim.state())
    print(f"{method}: symmetry error after {sim.steps} steps (t = {sim.t:.3f}): {err:.2e}")
    assert err <= 1e-12


def test_symmetry_is_bitwise_with_ieee_arithmetic(tmp_path):
    # Given the CLI's implosion at n = 41 (exact sums, and the CLI starts Taichi with fast-math off for them),
    # every method that conserves (classic, riemann, riemann-muscl), to t = 0.3: past the shock's reflection
    # at the corner and into the contact's instability, where float sums let round-off grow to 1e-13
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "tisph", f"{SCENES}/implosion.py", "--n", "41", "--t-end", "0.3",
                           "--frames", "3", "--renderer", "none", "--quiet", "--methods", "classic", "riemann",
                           "riemann-muscl", "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    # Then every output's mirror-symmetry error is exactly 0: each particle's p and rho equal its mirror's bit
    # for bit (integer sums do not depend on the neighbours' order; IEEE products and sums commute)
    sym = SCENE.hook("symmetry_error")
    for method in ("classic", "riemann", "riemann-muscl"):
        snaps = sorted((out / method).glob("snapshot_*.npz"))
        assert len(snaps) == 3, snaps
        for path in snaps:
            with np.load(path) as d:  # the scene-ordered fields: ident = scene index
                state = dict(x=d["out_x"], p=d["out_p"], rho=d["out_rho"], ident=np.arange(len(d["out_m"])))
            assert sym(state) == 0.0, (method, path.name, sym(state))


@pytest.mark.parametrize("geometry,n", [("quarter", 401), ("full", 41)])
def test_symmetry_matcher_pairs_by_identity(geometry, n):
    # Given the lattice of the scene (NumPy only) in any memory order, with the particles' scene indices
    cfg = SCENE.resolve([("n", n), ("geometry", geometry)])
    st0 = SCENE.initial_state(cfg)
    x = np.asarray(st0.x)
    perm = np.random.default_rng(0).permutation(len(x))
    p = np.cos(7 * x[:, 0]) + np.cos(7 * x[:, 1])   # a mirror-symmetric field
    state = dict(x=x[perm], p=p[perm], rho=1.0 + p[perm], ident=perm, t=0.0)
    sym = SCENE.hook("symmetry_error")
    # Then a symmetric field has error 0, and one defect of 0.1 reads 0.1 / max|p|, also at n = 401 where
    # round-off is largest relative to the spacing
    assert sym(state) == 0.0
    q = p.copy()
    q[5] += 0.1
    assert sym(dict(state, p=q[perm])) == pytest.approx(0.1 / np.abs(q).max(), rel=1e-12)
    # and it holds where a position matcher cannot: positions that meet (a clumped pair), positions in f32
    # with round-off, positions of particles that moved (matching does not look at x at all)
    xm = state["x"].copy()
    xm[:2] = xm[0]
    assert sym(dict(state, x=xm)) == 0.0
    x32 = (state["x"] * (1 + 3e-7 * np.random.default_rng(1).standard_normal(state["x"].shape)))
    assert sym(dict(state, x=x32.astype(np.float32), p=state["p"].astype(np.float32))) < 1e-6


@pytest.mark.parametrize("h_mode", ["constant", "adaptive"])
def test_quarter_equals_quadrant_of_full_box(cpu64, h_mode):
    # Given the quarter box and the paper's full box at the same spacing, with constant or adaptive h, When
    # both take the same 60 steps,
    cfg, quarter = make(21, h_mode=h_mode)
    _, full = make(21, geometry="full", h_mode=h_mode)
    assert cfg.h_mode == h_mode
    for _ in range(60):
        dt = quarter.dt
        quarter.step(dt)
        full.step(dt)
    a, b = quarter.state(), full.state()
    # Then the quadrant [0.3, 0.6]^2 of the full box, shifted by -0.3, is the quarter run: same positions
    # and fields to 1e-10 (the symmetry lines of the full box are the walls of the quarter; only the
    # summation order differs)
    sel = (b["x"][:, 0] > 0.3) & (b["x"][:, 1] > 0.3)
    assert sel.sum() == len(a["x"])
    xb = b["x"][sel] - 0.3
    ia = np.lexsort((np.round(a["x"][:, 1], 6), np.round(a["x"][:, 0], 6)))
    ib = np.lexsort((np.round(xb[:, 1], 6), np.round(xb[:, 0], 6)))
    assert np.abs(a["x"][ia] - xb[ib]).max() < 1e-10
    for key in ("p", "rho"):
        assert np.abs(a[key][ia] - b[key][sel][ib]).max() < 1e-10 * np.abs(a[key]).max()
    assert np.abs(a["v"][ia] - b["v"][sel][ib]).max() < 1e-10
    if h_mode == "adaptive":  # and h did adapt: it spans the light and the dense gas (measured 1.09 of its mean)
        assert np.ptp(a["h"]) > 0.5 * a["h"].mean()
        assert np.abs(a["h"][ia] - b["h"][sel][ib]).max() < 1e-10 * a["h"].max()


def closest_pair(x):
    """The smallest distance between two particles (brute force: the tests' n is small)."""
    d2 = ((x[:, None, :] - x[None, :, :]) ** 2).sum(axis=-1)
    np.fill_diagonal(d2, np.inf)
    return float(np.sqrt(d2.min()))


@pytest.mark.parametrize("kernel,density,clumps", [("gaussian-tc", "energy", False), ("gaussian-tc", "mass", False),
                                                   ("gaussian", "mass", True)])
def test_light_particles_do_not_clump(cpu64, kernel, density, clumps):
    # Given the implosion at n = 41 with riemann (constant h: behind the shock the light gas is compressed
    # 4-6x, so h grows to ~3 local spacings), at t = 0.05, 0.10, ..., 0.30 (after the start-up transient of
    # the diaphragm),
    cfg, sim = make(41, "riemann", kernel=kernel, density=density)
    dx = 0.3 / 41
    closest = []
    for t in np.arange(1, 7) * 0.05:
        sim.run(t)
        closest.append(closest_pair(sim.state()["x"]) / dx)
    print(f"{kernel}, density={density}: closest pair / dx at t = 0.05 ... 0.3: "
          + " ".join(f"{c:.3g}" for c in closest))
    if clumps:
        # Then the paper's set-up (its Gaussian, whose gradient vanishes at r -> 0, and eq. 1) lets pairs
        # collapse (measured 0.0036 dx by t = 0.3: the pressure conduction of u* removes the pressure that
        # would push them apart, docs/clumping.md): this shows the test can see clumping,
        assert min(closest) < 0.05
    else:
        # and the same W with the Thomas & Couchman gradient keeps every pair beyond 0.2 dx, with either
        # density (measured >= 0.22 with eq. 1, the scene's default, >= 0.31 with density=energy): shock
        # compression alone brings neighbours to ~0.3 dx here. (The paper's Gaussian with the energy-weighted
        # density does not collapse either, but comes to 0.105 dx at t = 0.05.)
        assert min(closest) > 0.2


def test_riemann_muscl_wall_layer_does_not_pair(cpu64):
    # Given riemann-muscl at n = 121 between t = 0.065 and 0.085, when the shock running along the wall x = 0
    # has compressed the light gas 4-5x and the first layer of particles sits 0.1-0.4 dx from the wall,
    cfg, sim = make(121, "riemann-muscl")
    dx = 0.3 / 121
    closest = []
    for t in (0.065, 0.07, 0.075, 0.08, 0.085):
        sim.run(t)
        closest.append(sim.closest_pair() / dx)
    print("riemann-muscl n = 121, closest pair / dx at t = 0.065 ... 0.085: "
          + " ".join(f"{c:.3g}" for c in closest))
    # Then no pair comes closer than 0.2 dx (issue 11's bound). With the reconstruction in a particle's pair
    # with its own mirror image, whose limiter cannot see a jump (docs/second_order.md S9), the wall-normal
    # motion of the first layer went undamped and a particle of the second layer came to 0.18 dx of one
    # pressed against the wall (t = 0.075, 0.08); with first-order dissipation in that pair every pair stays
    # beyond 0.28 dx in this window.
    assert min(closest) > 0.2


@pytest.fixture(scope="module")
def early(cpu64):
    cfg, sim = make(121)
    e0 = sim.totals()
    sim.run(0.05)
    return cfg, sim, e0


def test_early_time_diagonal_is_the_planar_riemann_problem(early):
    cfg, sim, _ = early
    st = sim.state()
    dx = 0.3 / 121
    # Given the particles on the diagonal at t = 0.05, before the shock reaches the corner (it is at s = 0.013
    # of 0 < s < 0.42) and before the waves from the diaphragm's wall junctions arrive: the lattice diagonal
    # x = y, whose particles stay on it bit for bit by the mirror symmetry (the scene's on_diagonal, which the
    # bench's implosion uses too),
    on, s = SCENE.hook("on_diagonal")(cfg, st["x"])
    rho_e, v_e, p_e = SCENE.hook("exact_diagonal")(cfg, s, sim.t)
    window = (0.05, 0.25)  # excludes the shock at the corner (s < 0.05); holds the contact and rarefaction
    l1 = l1_error(s, st["rho"][on], rho_e, window)
    # Then L1(rho) against the exact planar solution is below the resolution bound TV x 2h / L: SPH smears
    # each unit of the profile's total variation TV (contact 0.23 + rarefaction 0.54 in the window) over a
    # zone of about 2h, over a window of length L = 0.2 (first order in h; measured 0.0217 at n = 61 and
    # 0.0114 at n = 121, i.e. about half the bound; with `density=energy` 0.0144 and 0.0086)
    s_fine = np.linspace(*window, 4001)
    tv = np.abs(np.diff(SCENE.hook("exact_diagonal")(cfg, s_fine, sim.t)[0])).sum()
    h = cfg.options["h_factor"] * dx
    bound = tv * 2.0 * h / (window[1] - window[0])
    print(f"L1(rho) along the diagonal at t = 0.05: {l1:.4f} (bound {bound:.4f})")
    assert l1 < bound
    # and the star pressure p* = 0.337765 holds on the plateau between the contact (s = 0.064) and the
    # rarefaction tail (s = 0.114), more than 3h from both: within 3 % (measured 1.4 %: the plateau carries
    # the start-up disturbance of the sharp initial jump, a known SPH transient)
    plateau = (s > 0.075) & (s < 0.105)
    p_plateau = np.median(st["p"][on][plateau])
    assert abs(p_plateau - 0.337765) / 0.337765 < 0.03


def test_mass_and_energy_exact(early):
    cfg, sim, e0 = early
    e1 = sim.totals()
    # Given the sealed box (walls at rest do no work), Then mass is exact (particles carry it) and the total
    # energy is exact to round-off: riemann exchanges total energy pairwise (physics.md §5) and the kicks
    # give each particle's thermal energy its share minus its kinetic change (physics.md §9a), for any dt
    # (the kick without that step drifted 1e-6 at CFL 0.3). Bound: 1e-12, round-off of ~200 steps of sums
    # over 1700 particles is ~1e-14.
    assert e1["mass"] == e0["mass"]
    drift = abs(e1["energy"] - e0["energy"]) / e0["energy"]
    print(f"energy drift to t = 0.05: {drift:.2e}")
    assert drift < 1e-12


def tisph(*args):
    return subprocess.run([sys.executable, "-m", "tisph", *args], capture_output=True, text=True, timeout=900)


def test_restart_is_bitwise(tmp_path):
    # Given a run that writes snapshots at t = 0.02 and 0.04,
    common = [SCENES + "/implosion.py", "--method", "riemann", "--n", "21", "--t-end", "0.04", "--frames", "2",
              "--renderer", "none", "--quiet"]
    a = tisph(*common, "--out", str(tmp_path / "a"))
    assert a.returncode == 0, a.stderr
    # When a second run restarts from the t = 0.02 snapshot and continues to 0.04,
    b = tisph(*common, "--out", str(tmp_path / "b"), "--restart", str(tmp_path / "a/riemann/snapshot_0000.npz"))
    assert b.returncode == 0, b.stderr
    # Then its end state equals the uninterrupted run's bit for bit (the step is deterministic)
    za = np.load(tmp_path / "a/riemann/snapshot_0001.npz")
    zb = np.load(tmp_path / "b/riemann/snapshot_0001.npz")
    for key in ("x", "v", "u", "rho", "a", "du"):
        assert np.array_equal(za[key], zb[key]), key
    assert float(za["t"]) == float(zb["t"]) == 0.04


@pytest.mark.parametrize("scene", [SCENES + "/implosion.py", SCENES + "/shock_tube.py", SCENES + "/riemann_1d.py"])
@pytest.mark.parametrize("renderer", ["mpl", "none"])
def test_every_scene_runs_two_steps(tmp_path, scene, renderer):
    # Given any scene at a tiny resolution, When it runs 2 steps through the CLI with a renderer,
    res = tisph(scene, "--n", "21" if "implosion" in scene else "100", "--max-steps", "2", "--frames", "3",
                "--renderer", renderer, "--quiet", "--out", str(tmp_path), "--set",
                "stills=" if "implosion" in scene else "layout=equal_mass")
    # Then it completes, and writes diagnostics and metadata for each method (and MP4s for 2D with mpl)
    assert res.returncode == 0, res.stderr
    meta = json.loads((tmp_path / "riemann" / "meta.json").read_text())
    assert meta["steps"] == 2 and meta["failure"] is None
    if "implosion" in scene and renderer == "mpl":
        from tisph.output.video import probe
        n_frames, size = probe(tmp_path / "riemann_pressure.mp4")
        assert n_frames == 2 and size[0] % 2 == 0  # the t = 0 frame and the frame at the stop


def test_uniform_h_path_changes_no_bit():
    # Given the implosion at n = 31 (one h for every particle, constant h: the pair passes take hbar_ij = h_i,
    # passes.py `hbar`), run with the exact sums and IEEE arithmetic of the CLI, once on that path and once
    # on the general hbar_ij = (h_i + h_j)/2, for a method without and one with the gradient pass,
    code = """
import sys, numpy as np
from tisph import backend
import tisph.core.simulation as simulation
from tisph.scene import SCENES_DIR, load_scene
backend.init("cpu", "f64", fast_math=False)
sc = load_scene(SCENES_DIR / "implosion.py")
for method in ("riemann", "riemann-muscl"):
    out = []
    for uniform in (True, False):
        simulation.UNIFORM_H_PATH = uniform
        cfg = sc.resolve([("n", 31)])
        sim = simulation.Simulation(cfg, sc.initial_state(cfg), method=method)
        assert sim.uniform_h == uniform
        for _ in range(30):
            sim.step(sim.dt)
        out.append(sim.state())
    for key in ("x", "v", "u", "rho"):
        assert np.array_equal(out[0][key], out[1][key]), (method, key)
print("same bits")
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    # Then both give the same bits (h_i = h_j exactly, so (h_i + h_j)/2 = h_i: only where the compiler can
    # compute the kernel's h terms changes)
    assert proc.returncode == 0 and "same bits" in proc.stdout, proc.stderr[-3000:]
