"""Where a tube's L1(rho) error sits: its share per region between the exact waves (docs/bench.md, the
riemann-muscl section, "Where the excess sits").

    python benchmarks/error_regions.py tube2d 180 classic riemann-muscl    # the bench's planar 2D tube
    python benchmarks/error_regions.py mg83 225 classic riemann-muscl      # the 1D MG83 tube
    python benchmarks/error_regions.py implosion 101 classic riemann-muscl # the implosion diagonal, t = 0.05
    python benchmarks/error_regions.py implosion 121 --floor classic       # and the representation floor

For each method: the windowed L1(rho) of tisph.studies.bench (the problem's own evaluator) and, for the particles
in the same window, sum |rho - rho_exact| / (particles in the window) over the regions between the exact wave
positions (the regions' shares add up to L1) and over +-0.02 around each wave. Positions along the tube (x; s,
the distance along the implosion's diagonal, mirrored so that the waves keep their 1D names).

--floor (implosion only): first the same split for the scene's lattice moved by the exact planar flow map to
t = 0.05 and summed there (tisph/analysis/exact_motion.py): `floor-mass` is eq. (1), `floor-energy` the
energy-weighted density, what each estimate gives for particles that are exactly where the flow carries them
(docs/second_order.md S17).
"""
import json
import sys

import numpy as np

from tisph import backend

WAVES = ("left_head", "left_tail", "contact", "right_head")  # MG83: rarefaction head and tail, contact, shock


def implosion_waves(cfg, t):
    """{wave: s} of the planar Riemann problem along the implosion's diagonal at t (the diagonal_solver hook),
    mirrored so that the waves keep their 1D names."""
    from tisph.scene import SCENES_DIR, load_scene
    ex = load_scene(SCENES_DIR / "implosion.py").hook("diagonal_solver", "error_regions")(cfg)
    return {k: -v for k, v in ex.wave_positions(t).items() if k in WAVES}


def profile(problem, n, method):
    """(position, rho, rho_exact, {wave: position}, window, L1 of the bench's evaluator) at the problem's end."""
    from tisph.core.simulation import Simulation
    from tisph.scene import SCENES_DIR, load_scene
    from tisph.studies import bench
    cfg, init, errors, _ = bench.PROBLEMS[problem][0](n)
    sim = Simulation(cfg, init, method=method)
    sim.run(cfg.t_end)
    st, t = sim.state(), sim.t
    l1 = errors(st)["L1_rho"]
    if problem == "implosion":
        sc = load_scene(SCENES_DIR / "implosion.py")
        on, s = sc.hook("on_diagonal", "error_regions")(cfg, st["x"])
        exact = sc.hook("exact_diagonal", "error_regions")(cfg, s, t)[0]
        return s, st["rho"][on], exact, implosion_waves(cfg, t), (0.05, 0.25), l1
    sc = load_scene(SCENES_DIR / "shock_tube.py")
    ex = sc.hook("exact_solver", "error_regions")(cfg)
    x = st["x"][:, 0]
    waves = {k: v for k, v in ex.wave_positions(t).items() if k in WAVES}
    return x, st["rho"], ex.sample(x, t)[0], waves, sc.hook("L1_WINDOW", "error_regions"), l1


def floor_profiles(n):
    """{"floor-mass": ..., "floor-energy": ...}: (s, rho, rho_exact, waves, window, L1) as `profile` gives, for
    the implosion's lattice moved by the exact planar flow to the bench's t_end (before the shock reaches the
    corner), its diagonal particles' density sums there (exact_motion.implosion_floors)."""
    from tisph.analysis.exact_motion import implosion_floors
    from tisph.studies import bench
    cfg, init, _, _ = bench.PROBLEMS["implosion"][0](n)
    s, rho_e, rho_m, rho_u = implosion_floors(n, cfg.t_end)
    waves, window = implosion_waves(cfg, cfg.t_end), (0.05, 0.25)
    win = (s > window[0]) & (s < window[1])
    return {name: (s, rho, rho_e, waves, window, float(np.abs(rho - rho_e)[win].mean()))
            for name, rho in (("floor-mass", rho_m), ("floor-energy", rho_u))}


def regions(x, rho, exact, waves, window):
    err = np.abs(rho - exact)
    win = (x > window[0]) & (x < window[1])
    nwin = win.sum()
    edges = sorted([window[0], window[1]] + [v for v in waves.values() if window[0] < v < window[1]])
    between = {f"{a:.3f}..{b:.3f}": float(err[win & (x > a) & (x < b)].sum() / nwin)
               for a, b in zip(edges[:-1], edges[1:])}
    near = {k: float(err[win & (np.abs(x - v) < 0.02)].sum() / nwin) for k, v in waves.items()}
    return between, near


def main(argv):
    problem, n, methods = argv[0], int(argv[1]), argv[2:]
    floor = "--floor" in methods
    methods = [m for m in methods if m != "--floor"]
    if floor and problem != "implosion":
        raise SystemExit("--floor: only for the implosion (a planar flow with an exact solution)")
    backend.import_taichi()  # its banner on stderr: stdout holds only the JSON lines
    rows = floor_profiles(n) if floor else {}
    if methods:
        backend.init("cpu", "f64", fast_math=problem != "implosion")  # the implosion's exact sums run IEEE
    for method in list(rows) + methods:
        x, rho, exact, waves, window, l1 = rows[method] if method in rows else profile(problem, n, method)
        between, near = regions(x, rho, exact, waves, window)
        print(json.dumps(dict(problem=problem, n=n, method=method, L1_rho=round(l1, 7),
                              waves={k: round(v, 4) for k, v in waves.items()},
                              between={k: round(v, 7) for k, v in between.items()},
                              near={k: round(v, 7) for k, v in near.items()})), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
