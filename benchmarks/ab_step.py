"""Per-step cost of variants of one scene, in one process (ratios are what this measures; benchmarks/NOTES.md).

    python benchmarks/ab_step.py implosion 101 0.05 constant adaptive            # h_mode, at t = 0.05
    python benchmarks/ab_step.py noh 100 0.3 adaptive:acoustic adaptive:two-shock  # h_mode:impedance
    METHOD=riemann-muscl BLOCKS=8 python benchmarks/ab_step.py sedov 104 0.01 adaptive

Each variant is stepped to t0, then the variants alternate blocks of 5 steps; the minimum block time per step
is printed with its ratio to the first variant, the pairs per particle and the cells in use.
"""
import os
import sys

from step_cost import best_step_times, warmed  # benchmarks/step_cost.py (this folder)
from tisph import backend
from tisph.scene import SCENES_DIR, load_scene


def main(argv):
    scene, n, t0, modes = argv[0], int(argv[1]), float(argv[2]), argv[3:]
    backend.init("cpu", "f64")
    sc = load_scene(SCENES_DIR / f"{scene}.py")
    sims = {}
    for md in modes:
        hm, _, imp = md.partition(":")
        cfg = sc.resolve([("n", n), ("t_end", 10.0), ("h_mode", hm)] + ([("impedance", imp)] if imp else []))
        sims[md] = warmed(sc, cfg, os.environ.get("METHOD", "riemann"), t0, warm=0)
    best = best_step_times(sims, blocks=int(os.environ.get("BLOCKS", "6")))
    for m in modes:
        s = sims[m]
        print(f"{scene} n={n} t0={t0} {m:22s} {best[m] * 1e3:8.2f} ms/step  ratio {best[m] / best[modes[0]]:.2f}  "
              f"pairs/particle {s.count_pairs() / s.n:.1f}  cells {s.grid.cells_in_use}")


if __name__ == "__main__":
    main(sys.argv[1:])
