"""The Sedov-Taylor blast (scenes/sedov.py; problems.md §7): the energy deposit, the radial metrics on the exact
state, the 3D shock radius at a small N, two steps through the CLI, and the scene's bad input. The exact
solution itself (xi0, alpha and the profiles against Kamm & Timmes 2007, Ostriker & McKee 1988 and Sedov's
tables, to 1e-3 or better) is tested in tests/test_similarity.py."""
import json

import numpy as np
import pytest

from tisph.cli import main
from tisph.scene import SCENES_DIR, load_scene

SCENE = load_scene(SCENES_DIR / "sedov.py")
SEDOV = SCENE.module


def cli(capsys, *args):
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err


# ---------------------------------------------------------------- set-up (NumPy only)
@pytest.mark.parametrize("sets, dim, n", [([], 2, 104), ([("geometry", "spherical")], 3, 30),
                                          ([("geometry", "spherical"), ("n", 11)], 3, 11)])
def test_the_energy_goes_kernel_weighted_to_the_particles_within_h(sets, dim, n):
    cfg = SCENE.resolve(sets)
    init = SCENE.initial_state(cfg)
    assert cfg.dim == dim and cfg.n == n and len(init.m) == n ** dim and cfg.walls == (True,) * dim
    x, u, m = np.asarray(init.x), np.asarray(init.u), np.asarray(init.m)
    np.testing.assert_array_equal(x[::-1], -x)
    r = np.sqrt((x * x).sum(axis=1))
    h = cfg.eta_h / n
    u_amb = 1e-6 / ((cfg.gamma - 1.0) * 1.0)
    hot = u > 2 * u_amb
    # every heated particle lies within h of the centre, every particle within h is heated,
    assert hot.any() and np.array_equal(hot, r < h)
    # the deposit is E = 1 exactly, its weights follow the kernel (equal r, equal u; closer, hotter),
    assert np.sum(m * (u - u_amb)) == pytest.approx(1.0, rel=1e-12)
    w = (u - u_amb)[hot] * m[hot]
    np.testing.assert_allclose(w / w.sum(), (wk := SEDOV.kernel_shape(cfg.kernel, r[hot] / h)) / wk.sum(), rtol=1e-9)
    # and at the default n the shock stays clear of the walls' ghosts: R(t_end) < 0.5 - 3 h
    assert n < 30 or SEDOV.solution(cfg).shock_radius(cfg.t_end) < 0.5 - 3 * h
    if dim == 3:
        assert cfg.kernel == "cubic" and cfg.eta_h == 1.2 and cfg.t_end == 0.05


def test_error_norms_of_the_exact_solution():
    # Given the exact 2D solution at t = 0.1 on a fine lattice (shells of dx/2 = 0.0048 at n = 104),
    from tisph.lattice import cell_centred
    cfg = SCENE.resolve([])
    x, sp = cell_centred((-0.5, -0.5), (0.5, 0.5), (600, 600))
    r = np.hypot(x[:, 0], x[:, 1])
    rho, vr, p = SEDOV.exact(cfg, r, 0.1)
    rho = np.maximum(rho, 1e-12)
    state = dict(x=x, v=vr[:, None] * x / r[:, None], rho=rho, p=p, m=rho * sp[0] * sp[1], t=0.1,
                 u=p / ((cfg.gamma - 1.0) * rho))
    norms = SCENE.hook("error_norms")(cfg, state)
    R = SEDOV.solution(cfg).shock_radius(0.1)
    # Then the shock is found at R(t) to one shell, the peak shell holds most of the strong-shock density 4,
    assert norms["shock_radius_exact"] == pytest.approx(R) and abs(norms["shock_radius"] - R) < 0.0048
    assert abs(norms["shock_radius_axis_error"]) < 0.0048 / R and abs(norms["shock_radius_diag_error"]) < 0.0048 / R
    assert norms["rho_peak_ratio"] > 0.8 and norms["rho_max_ratio"] == pytest.approx(1.0, abs=0.02)
    # the L1 norms are small (the particles sample the exact profile), and the energy is E to quadrature error
    assert norms["L1_rho_bins"] < 0.02 and norms["L1_rho"] < 1e-12 and norms["L1_p"] < 1e-12
    assert abs(norms["energy_error"]) < 0.02


# ---------------------------------------------------------------- SPH
def test_3d_shock_radius_at_small_n(cpu64):
    """3D at n = 24 (13824 particles), riemann (two-shock impedances, adaptive h: the scene's defaults), t = 0.05:
    the shock at R = 0.347 is ~8 particle spacings out. Measured: shock_radius_error +0.039 (axis +0.051,
    diagonal +0.042); the error falls as the front spans more spacings (n = 24, t = 0.02: +0.110; n = 30:
    +0.059 at t = 0.02, +0.017 at t = 0.05). With Z = rho c (`impedance=acoustic`) the radius came out at
    -0.022 at t = 0.02 only because jets along the lattice diagonals (+0.71 there) offset a lagging axis.
    The total energy is exact to round-off (physics.md §9a; the kicks without the work step lost 8e-4 of E at
    47^3, most of it in the first steps while the blast spans a few particles)."""
    from tisph.core.simulation import Simulation
    cfg = SCENE.resolve([("geometry", "spherical"), ("n", 24), ("t_end", 0.05)])
    sim = Simulation(cfg, SCENE.initial_state(cfg), method="riemann")
    sim.run(0.05)
    norms = SCENE.hook("error_norms")(cfg, sim.state())
    print({k: round(v, 4) for k, v in norms.items()}, norms["energy_error"])
    assert abs(norms["shock_radius_error"]) < 0.10
    assert abs(norms["energy_error"]) < 1e-12


def test_two_steps_through_the_cli(capsys, tmp_path):
    # riemann runs; classic fails at step 1 (the cold particle next to the hot ones cools below u = 0: the
    # failure of its symmetric energy equation in the 1D strong shock, docs/stability.md): exit 1, both reported
    code, err = cli(capsys, SCENE.path, "--n", 16, "--max-steps", 2, "--quiet", "--renderer", "none",
                    "--methods", "classic", "riemann", "--out", tmp_path)
    rows = {r["method"]: r for r in json.loads((tmp_path / "metrics.json").read_text())}
    assert rows["riemann"]["steps"] == 2 and rows["riemann"]["failure"] == ""
    assert np.isfinite(rows["riemann"]["shock_radius"]) and np.isfinite(rows["riemann"]["energy_error"])
    assert code == 1 and "classic: run failed at step 1" in rows["classic"]["failure"] and " u = -" in err
    assert (tmp_path / "radial_profiles.png").stat().st_size > 0


@pytest.mark.parametrize("sets, words", [
    (["E=0"], ("E must be", "> 0")),
    (["E=-1"], ("E must be", "> 0")),
    (["blast_h=0.1"], ("blast region", "no particle")),
    (["boundary=open", "walls=true,true"], ("axis x", "walls and an open boundary", "same axis")),
    (["boundary=walls", "walls=true,false"], ("axis y", "same axis")),
])
def test_bad_input_is_one_line_exit_2(capsys, sets, words):
    code, err = cli(capsys, SCENE.path, "--quiet", "--set", *sets)
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    for w in words:
        assert w.lower() in lines[0].lower(), err


def test_adaptive_restart_is_bitwise(capsys, tmp_path):
    # Given the 2D blast with adaptive h (the per-cell neighbour reach, core/neighbours.py update_reach),
    # writing snapshots at t = 0.005 and 0.01,
    common = [SCENE.path, "--method", "riemann", "--n", "24", "--t-end", "0.01", "--frames", "2", "--renderer",
              "none", "--quiet", "--set", "stills="]
    assert cli(capsys, *common, "--out", tmp_path / "a")[0] == 0
    # When a second run restarts from the first snapshot and continues,
    code, err = cli(capsys, *common, "--out", tmp_path / "b", "--restart", tmp_path / "a/riemann/snapshot_0000.npz")
    assert code == 0, err
    # Then the end states are equal bit for bit (h, h_min and the cells' reach follow from the snapshot)
    za, zb = (np.load(tmp_path / d / "riemann/snapshot_0001.npz") for d in ("a", "b"))
    for key in ("x", "v", "u", "h", "rho", "a", "du"):
        assert np.array_equal(za[key], zb[key]), key
