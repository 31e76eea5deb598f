"""A grid reference for the implosion's first instants: 2D Euler on the quarter box by a finite-volume scheme.

    python benchmarks/implosion_grid_reference.py --cells 400 --t 0.04 --sph riemann:121 riemann-muscl:121
    python benchmarks/implosion_grid_reference.py --box --cells 800 --t 0.05 --sph classic:121 riemann-muscl:121 \
        riemann-muscl:121:density=energy --grid-cache /tmp/grid801.npz    # whole-box L1 against the grid
    python benchmarks/implosion_grid_reference.py --jet --cells 200 --t 2.5    # the low gas at t = 2.5 (7 min)

The quarter box [0, 0.3]^2 of scenes/implosion.py (rho = 0.125, p = 0.14 where x + y < 0.15, rho = p = 1 elsewhere,
gamma = 1.4, reflecting walls) on a grid of cells x cells by tisph.analysis.euler_grid (MUSCL-Hancock, HLLC).
The grid starts from the scene's own initial state on its lattice for n = cells (odd: no cell on the diaphragm).
A check, not a solver of the project: it conserves mass to round-off; along the diagonal at t = 0.05 with
201^2 cells its L1(rho) against the exact planar Riemann problem (the scene's exact_diagonal) over
0.05 < s < 0.25 is 0.0032 (tests/test_grid_reference.py), and grids of 400^2 and 800^2 cells differed by
0.0006 in L1(rho) over the box.

It prints the lowest v_y (the flow along the wall x = 0, towards the corner) in each of the first columns of
cells, and the same for the first layers of particles of each SPH run named by --sph (method:n; float sums):
the oblique incident shock meets the wall in a Mach reflection, whose stem drives a thin jet along the wall
(docs/second_order.md S15).
"""
import argparse

import numpy as np

from step_cost import _sets  # benchmarks/step_cost.py (this folder)
from tisph.analysis.euler_grid import box_errors, cached_grid, implosion_grid, low_gas_extent
from tisph.scene import SCENES_DIR, load_scene

SCENE = SCENES_DIR / "implosion.py"


def grid_wall_jet(cells, t, columns=6):
    """(cells per side, steps, [(x, lowest v_y, its y)] for the first `columns` columns of cells at time t)."""
    xc, W, steps = implosion_grid(cells, t)
    rows = []
    for i in range(columns):
        k = int(np.argmin(W[2][i]))
        rows.append((float(xc[i]), float(W[2][i, k]), float(xc[k])))
    return len(xc), steps, rows


def sph_state(method, n, t, sets=()):
    """(Simulation, state) of the implosion at n run to t with the scene's settings plus `sets` (key, value)."""
    from tisph import backend
    backend.init("cpu", "f64", quiet=True)
    from tisph.core.simulation import Simulation
    sc = load_scene(SCENE)
    cfg = sc.resolve([("n", n)] + list(sets))
    sim = Simulation(cfg, sc.initial_state(cfg), method=method)
    sim.run(t)
    return sim, sim.state()


def sph_wall_jet(method, n, t, layers=4):
    """(steps, [(x, lowest v_y, its y)] for the first `layers` lattice columns of particles, SPH at time t)."""
    sim, st = sph_state(method, n, t, [("sums", "float")])
    x, v = st["x"], st["v"]
    dx = (sim.cfg.box_hi[0] - sim.cfg.box_lo[0]) / round(np.sqrt(len(x)))  # the scene's lattice (it makes n odd)
    rows = []
    for layer in range(layers):
        sel = np.abs(x[:, 0] - (layer + 0.5) * dx) < 0.5 * dx
        k = int(np.argmin(v[sel, 1]))
        rows.append(((layer + 0.5) * dx, float(v[sel, 1][k]), float(x[sel, 1][k])))
    return sim.steps, rows


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cells", type=int, nargs="+", default=[400])
    p.add_argument("--t", type=float, default=0.04)
    p.add_argument("--sph", nargs="*", default=[], help="method:n, e.g. riemann-muscl:121")
    p.add_argument("--box", action="store_true", help="instead: whole-box L1 of rho, p and |v| of each --sph run (the scene's "
                   "exact sums; method:n or method:n:key=value,...) against the finest grid, at --t")
    p.add_argument("--grid-cache", default=None, help="(--box, or --jet with one --cells) an .npz file that keeps the "
                   "grid solution between runs (read if it holds the same cells and t, else written)")
    p.add_argument("--jet", action="store_true", help="instead: how far the low gas (rho < 0.6) reaches along the "
                   "diagonal and along the wall at --t (t = 2.5: Liska & Wendroff's jet), for each of --cells")
    a = p.parse_args(argv)
    if a.jet:
        for cells in a.cells:
            xc, W, steps = cached_grid(cells, a.t, a.grid_cache if len(a.cells) == 1 else None)
            d, w, lo = low_gas_extent(xc, W[0])
            print(f"grid {len(xc)}^2 to t = {a.t}, {steps} steps: rho < 0.6 reaches s = {d:.4f} along the diagonal, "
                  f"x = {w:.4f} along the wall (ratio {d / w:.2f}); lowest rho {lo:.3f}")
        return
    if a.box:
        xc, W, steps = cached_grid(max(a.cells), a.t, a.grid_cache)
        print(f"grid {len(xc)}^2 to t = {a.t}, {steps} steps")
        for spec in a.sph:
            method, n, kv = (spec.split(":", 2) + [""])[:3]
            sim, st = sph_state(method, int(n), a.t, _sets(kv))
            err = box_errors(xc, W, st)
            for name, label in (("rho", "L1(rho)"), ("p", "L1(p)  "), ("v", "L1(|v|)")):
                e = err[name]
                print(f"{spec}: {label} {e[0]:.5f} (volume-weighted {e[1]:.5f}; within 0.02 of the walls x = 0, "
                      f"y = 0 {e[2]:.5f}, elsewhere {e[3]:.5f})" + (f", {sim.steps} steps" if name == "rho" else ""))
        return
    for cells in a.cells:
        n, steps, rows = grid_wall_jet(cells, a.t)
        print(f"grid {n}^2, {steps} steps: " + "; ".join(f"x = {x:.4f}: {v:.3f} (y = {y:.4f})" for x, v, y in rows))
    for spec in a.sph:
        method, n = spec.split(":")
        steps, rows = sph_wall_jet(method, int(n), a.t)
        print(f"{method} n = {n}, {steps} steps: " + "; ".join(f"x = {x:.4f}: {v:.3f} (y = {y:.4f})" for x, v, y in rows))


if __name__ == "__main__":
    main()
