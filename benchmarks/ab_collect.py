"""A step with the pairs collected before the hook (CellGrid.for_each_pair) against the branch-free candidate rows
(for_each_candidate), in one process, the two alternating in blocks of 5 steps (docs/performance.md §2g).

    python benchmarks/ab_collect.py 81 classic riemann riemann-muscl                 # implosion n = 81, t = 0
    T0=0.3 THREADS=1 python benchmarks/ab_collect.py 81 riemann                      # a disordered state, 1 thread
    python benchmarks/ab_collect.py 201 riemann:h_mode=adaptive                      # method:key=value,...

Exact sums and fast-math off, as the implosion runs (the scene's defaults; SCENE=name for another scene). Each
Simulation is built with core.tuning.COMPACT forced, stepped to T0, then the minimum block time per step is printed
with the ratio collected / rows.
"""
import os
import sys

from step_cost import best_step_times, method_and_sets, warmed  # benchmarks/step_cost.py (this folder)
from tisph import backend
from tisph.core import tuning
from tisph.scene import SCENES_DIR, load_scene


def main(argv):
    backend.init("cpu", "f64", fast_math=False, threads=int(os.environ.get("THREADS", "2")))
    sc = load_scene(SCENES_DIR / (os.environ.get("SCENE", "implosion") + ".py"))
    n, t0, sims = int(argv[0]), float(os.environ.get("T0", "0")), {}
    for spec in argv[1:]:
        method, sets = method_and_sets(spec, n)
        for collect in (False, True):
            tuning.COMPACT = collect
            sims[(spec, collect)] = warmed(sc, sc.resolve(sets), method, t0)
    tuning.COMPACT = None
    best = best_step_times(sims, blocks=int(os.environ.get("BLOCKS", "6")))
    for spec in argv[1:]:
        rows, coll = best[(spec, False)], best[(spec, True)]
        print(f"{spec} n={n} t0={t0}: rows {rows * 1e3:.2f} ms, collected {coll * 1e3:.2f} ms, ratio {coll / rows:.3f}")


if __name__ == "__main__":
    main(sys.argv[1:])
