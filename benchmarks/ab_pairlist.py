"""A step with the step's pair list (core/pair_list.py: the density pass records its pairs, the later passes replay
them) against every pass walking its own rows, as before it (the density pass on its candidate rows at constant h),
in one process, the two alternating in blocks of 5 steps (docs/performance.md §2i).

    python benchmarks/ab_pairlist.py 315 riemann classic riemann-muscl          # implosion n = 315, t = 0, float sums
    SUMS=exact THREADS=1 T0=0.3 python benchmarks/ab_pairlist.py 81 riemann     # the main job's case
    SCENE=noh python benchmarks/ab_pairlist.py 100 riemann                      # adaptive h

SUMS: float (default, with fast-math) or exact (fast-math off, the implosion's setting). Each Simulation is
stepped to T0, then the minimum (and median) block time per step is printed with the ratio list / walk and,
for each variant, the ratio to the first method's (the cost of a step of one method against another).
"""
import os
import sys
import time

import numpy as np

from step_cost import warmed  # benchmarks/step_cost.py (this folder)
from tisph import backend
from tisph.core import passes, simulation
from tisph.scene import SCENES_DIR, load_scene


def main(argv):
    sums = os.environ.get("SUMS", "float")
    backend.init("cpu", "f64", fast_math=False if sums == "exact" else None,
                 threads=int(os.environ.get("THREADS", "2")), quiet=True)
    sc = load_scene(SCENES_DIR / (os.environ.get("SCENE", "implosion") + ".py"))
    n, t0, blocks = int(argv[0]), float(os.environ.get("T0", "0")), int(os.environ.get("BLOCKS", "8"))
    cfg = sc.resolve([("n", n), ("t_end", 10.0), ("sums", sums)])
    sims = {}
    for method in argv[1:]:
        for way, listed in (("walk", False), ("list", True)):
            simulation.PAIR_LIST = passes.DENSITY_COLLECTS = listed
            s = warmed(sc, cfg, method, t0, warm=3)
            assert (s.pairs is not None) == (listed and s.passes.compact)
            sims[(method, way)] = s
    simulation.PAIR_LIST = passes.DENSITY_COLLECTS = True
    times = {k: [] for k in sims}
    for _ in range(blocks):
        for k, s in sims.items():
            a = time.perf_counter()
            for _ in range(5):
                s.step(s.dt)
            times[k].append((time.perf_counter() - a) / 5)
    first = argv[1]
    print(f"{os.environ.get('SCENE', 'implosion')} n = {n}, N = {next(iter(sims.values())).n}, {sums} sums, "
          f"t0 = {t0}, {blocks} blocks of 5 steps; ms a step, minimum (median)")
    for method in argv[1:]:
        w, li = times[(method, "walk")], times[(method, "list")]
        rel = {way: min(times[(method, way)]) / min(times[(first, way)]) for way in ("walk", "list")}
        print(f"{method:18s} walk {1e3 * min(w):7.2f} ({1e3 * np.median(w):7.2f})  list {1e3 * min(li):7.2f} "
              f"({1e3 * np.median(li):7.2f})  list / walk {min(li) / min(w):.3f}  "
              f"/ {first}: walk {rel['walk']:.3f}, list {rel['list']:.3f}")


if __name__ == "__main__":
    main(sys.argv[1:])
