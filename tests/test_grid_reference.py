"""The grid reference of tisph.analysis.euler_grid (a finite-volume Euler solver, not an SPH method): it conserves,
keeps the implosion's mirror symmetry, matches the exact planar Riemann problem along the implosion's diagonal;
and riemann-muscl is closer to it than riemann over the implosion's whole quarter box (docs/second_order.md S15),
and closer than classic in pressure after the reflections, at t = 0.2 (S18)."""
import dataclasses

import numpy as np
import pytest

from tisph.analysis.euler_grid import box_errors, box_l1, implosion_grid, initial_cells, low_gas_extent, run, sample
from tisph.scene import SCENES_DIR, load_scene

SCENE = load_scene(SCENES_DIR / "implosion.py")


@pytest.fixture(scope="module")
def grid200():
    # the scene's own initial state on its lattice for n = 200 (the scene makes n odd: 201 cells a side, none on
    # the diaphragm x + y = 0.15), run on as many cells to t = 0.05
    cfg = SCENE.resolve([("n", 200)])
    rho0, p0 = initial_cells(SCENE.initial_state(cfg), 0.0, 0.3)
    xc, W, steps = run(rho0, p0, 0.3, 0.05, cfg.gamma)
    return rho0, xc, W


def test_initial_cells_refuse_a_state_off_the_lattice():
    # Given the scene's initial state, Then the cells hold its two states (the low one in the triangle x + y < 0.15),
    cfg = SCENE.resolve([("n", 21)])
    init = SCENE.initial_state(cfg)
    rho0, p0 = initial_cells(init, 0.0, 0.3)
    xc = (np.arange(21) + 0.5) * (0.3 / 21)
    low = xc[:, None] + xc[None, :] < 0.15
    assert np.array_equal(rho0, np.where(low, 0.125, 1.0)) and np.array_equal(p0, np.where(low, 0.14, 1.0))
    # and a state that is not on that lattice (moved particles) or not at rest is refused in one line
    moved = dataclasses.replace(init, x=init.x + 1e-3)
    with pytest.raises(ValueError, match="cell-centred square lattice"):
        initial_cells(moved, 0.0, 0.3)
    moving = dataclasses.replace(init, v=init.v + 1.0)
    with pytest.raises(ValueError, match="at rest"):
        initial_cells(moving, 0.0, 0.3)


def test_sample_is_exact_for_linear_fields():
    # Given a linear field on cell centres, Then the bilinear sample at any point between them is exact (to
    # round-off), and beyond the outermost centres it is the nearest centre's value (to 1e-12 of a cell's
    # difference: the clip keeps the last index inside by 1e-12)
    xc = (np.arange(10) + 0.5) * 0.03
    X, Y = np.meshgrid(xc, xc, indexing="ij")
    q = 2.0 * X - 3.0 * Y + 1.0
    pts = np.random.default_rng(1).uniform(xc[0], xc[-1], (200, 2))
    assert np.allclose(sample(xc, q, pts), 2.0 * pts[:, 0] - 3.0 * pts[:, 1] + 1.0, rtol=0, atol=1e-14)
    assert np.allclose(sample(xc, q, np.array([[0.0, 0.0], [0.3, 0.3]])), [q[0, 0], q[-1, -1]], rtol=0, atol=1e-12)


def test_box_errors_measure_each_field_against_the_grid():
    # Given any grid state (rho, u, v, p) and particles on its cell centres that carry it with rho off by 0.01 and
    # the velocity off by (0.003, 0.004), p unchanged,
    rng = np.random.default_rng(2)
    xc = (np.arange(12) + 0.5) * 0.025
    W = rng.uniform(0.5, 2.0, (4, 12, 12))
    X, Y = np.meshgrid(xc, xc, indexing="ij")
    st = {"x": np.stack([X.ravel(), Y.ravel()], 1), "rho": W[0].ravel() + 0.01, "p": W[3].ravel().copy(),
          "v": np.stack([W[1].ravel() + 0.003, W[2].ravel() + 0.004], 1), "m": np.full(144, 1e-3)}
    err = box_errors(xc, W, st)
    # Then every mean of L1(rho) is 0.01, of L1(p) 0 and of L1(|v|) the length of the offset, 0.005, to the
    # round-off of the bilinear weights at the centres (sample's clip keeps the last index 1e-12 of a cell inside,
    # which weighs a neighbour by up to 1e-12 in the outermost row: 1e-12 bounds it for differences below 1.5),
    # and box_l1 is the rho entry
    for name, want in (("rho", 0.01), ("p", 0.0), ("v", 0.005)):
        assert np.allclose(err[name], want, rtol=0, atol=1e-12), (name, err[name])
    assert box_l1(xc, W[0], st) == err["rho"]


def test_low_gas_extent_tells_a_quarter_disc_from_a_diagonal_finger():
    # Given gas of rho = 0.4 in a quarter disc of radius 0.06 about the corner, rho = 1 elsewhere (100^2 cells of
    # 0.003), and the same with a finger of low gas along the diagonal out to s = 0.15 (width 0.01),
    xc = (np.arange(100) + 0.5) * 0.003
    X, Y = np.meshgrid(xc, xc, indexing="ij")
    disc = np.where(np.hypot(X, Y) < 0.06, 0.4, 1.0)
    s, off = (X + Y) / np.sqrt(2.0), np.abs(X - Y) / np.sqrt(2.0)
    finger = np.where((s < 0.15) & (off < 0.005), 0.4, disc)
    # Then the disc reaches about 0.06 both ways (its farthest cell: within one diagonal cell spacing, sqrt 2 x
    # 0.003, of the radius), a ratio within 0.1 of 1, and the finger only along the diagonal, to 0.15
    d, w, lo = low_gas_extent(xc, disc)
    assert 0.06 - np.sqrt(2.0) * 0.003 <= d < 0.06 and 0.057 <= w < 0.06 and abs(d / w - 1.0) < 0.1 and lo == 0.4
    d, w, _ = low_gas_extent(xc, finger)
    assert 0.15 - np.sqrt(2.0) * 0.003 <= d < 0.15 and 0.057 <= w < 0.06
    # and a field with no low gas reaches nowhere
    assert low_gas_extent(xc, np.ones((100, 100)))[:2] == (0.0, 0.0)


def test_grid_conserves_mass_and_keeps_the_mirror_symmetry(grid200):
    rho0, xc, W = grid200
    dx = xc[1] - xc[0]
    # Given the implosion on 201^2 cells to t = 0.05 (the shock has not yet reached the corner), Then the mass is
    # that of t = 0 to round-off (a finite-volume update: the fluxes cancel between cells, and the mirrored
    # ghost cells give zero mass flux through the walls; 1e-13 bounds ~300 steps of f64 sums over 4e4 cells),
    assert abs(W[0].sum() - rho0.sum()) * dx * dx <= 1e-13 * rho0.sum() * dx * dx
    # and the state is symmetric under x <-> y to round-off (the x and y sweeps are the same arithmetic with u
    # and v swapped; only the order of the two predictor terms differs: 1e-12 of the field's range)
    assert np.max(np.abs(W[0] - W[0].T)) <= 1e-12
    assert np.max(np.abs(W[3] - W[3].T)) <= 1e-12
    assert np.max(np.abs(W[1] - W[2].T)) <= 1e-12


def test_grid_diagonal_is_the_planar_riemann_problem(grid200):
    _, xc, W = grid200
    cfg = SCENE.resolve([("n", 121)])
    # Given the cells on the diagonal at t = 0.05 and the exact planar Riemann problem along it (the same
    # exact_diagonal and window as tests/test_implosion.py),
    s = np.sqrt(2.0) * xc
    rho_e = SCENE.hook("exact_diagonal")(cfg, s, 0.05)[0]
    win = (s > 0.05) & (s < 0.25)
    l1 = np.abs(np.diag(W[0]) - rho_e)[win].mean()
    # Then L1(rho) is below the resolution bound TV x 2 dx_s / L of a scheme that smears each jump over about
    # two cells (dx_s = sqrt 2 dx, the cell spacing along the diagonal; TV = 0.77 in the window, L = 0.2):
    # measured 0.0032 with 201^2 cells against the bound 0.0163
    bound = 0.77 * 2.0 * np.sqrt(2.0) * (xc[1] - xc[0]) / 0.2
    print(f"grid {len(xc)}^2: diagonal L1(rho) {l1:.4f} (bound {bound:.4f})")
    assert l1 < bound


@pytest.mark.slow
def test_riemann_muscl_is_closer_to_the_grid_than_riemann(cpu64, grid200):
    from tisph.core.simulation import Simulation
    _, xc, W = grid200
    # Given the implosion at n = 61 to t = 0.05 (the scene's exact sums), every particle of the quarter box
    # against the grid solution at its position,
    l1 = {}
    for method in ("riemann", "riemann-muscl"):
        cfg = SCENE.resolve([("n", 61)])
        sim = Simulation(cfg, SCENE.initial_state(cfg), method=method)
        sim.run(0.05)
        l1[method] = box_l1(xc, W[0], sim.state())[0]
    print(f"whole-box L1(rho) against the 201^2 grid at n = 61: {l1}")
    # Then riemann-muscl's L1(rho) is below riemann's (measured 0.0091 against 0.0115; 0.0059 against 0.0082 at
    # n = 121 against 801^2 cells): its dissipation is second order where the flow is smooth. The grid's own
    # error (even grids of 200^2 and 800^2 cells differed by 0.0018 in L1(rho)) enters both alike and is smaller
    # than the gap.
    assert l1["riemann-muscl"] < l1["riemann"]


def test_riemann_muscl_pressure_beats_classic_after_the_reflections(cpu64):
    from tisph.core.simulation import Simulation
    # Given the quarter box at t = 0.2, the paper's first still (the shock has reflected off both walls and the
    # corner, the reflections have crossed the contact), on the grid of 201^2 cells from the scene's own state,
    xc, W, _ = implosion_grid(200, 0.2)
    # and classic and riemann-muscl at n = 61 to the same time (the scene's exact sums),
    err = {}
    for method in ("classic", "riemann-muscl"):
        c = SCENE.resolve([("n", 61)])
        sim = Simulation(c, SCENE.initial_state(c), method=method)
        sim.run(0.2)
        err[method] = box_errors(xc, W, sim.state())
    print({m: {k: round(v[0], 5) for k, v in e.items()} for m, e in err.items()})
    # Then over the whole box riemann-muscl's L1(p) is below 0.85x classic's (measured 0.0186 against 0.0278, 0.67x;
    # 0.70x against 401^2 cells, 0.63-0.72x at n = 61-241, docs/second_order.md S18): the reconstructed Riemann
    # pressure is the more accurate after the reflections. The grid's own error (201^2 against 401^2 cells: 0.0018 in L1(p), a tenth of the SPH
    # errors here) enters both alike and cannot close a 15 % gap; and its L1(rho) is within 10 % of classic's
    # (measured 0.0224 against 0.0230, 0.97x)
    assert err["riemann-muscl"]["p"][0] < 0.85 * err["classic"]["p"][0]
    assert err["riemann-muscl"]["rho"][0] < 1.1 * err["classic"]["rho"][0]
