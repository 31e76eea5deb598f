"""Cost of one step per method, in one process (ratios are what this measures; see benchmarks/NOTES.md).

    python benchmarks/step_cost.py 315 riemann riemann-muscl     # implosion quarter box, n = 315 (~1e5)
    python benchmarks/step_cost.py 201 riemann@gaussian riemann@gaussian-tc   # method@kernel

After 3 warm-up steps, the minimum over 3 blocks of 5 steps, the methods alternating; the first is the base.
"""
import sys
import time

from tisph import backend
from tisph.core.simulation import Simulation
from tisph.scene import SCENES_DIR, load_scene


def main(argv):
    n, methods = int(argv[0]), argv[1:] or ["riemann", "riemann-muscl"]
    backend.init("cpu", "f64")
    sc = load_scene(SCENES_DIR / "implosion.py")
    sims = {}
    for m in methods:
        method, _, kernel = m.partition("@")
        cfg = sc.resolve([("n", n), ("t_end", 1.0)] + ([("kernel", kernel)] if kernel else []))
        sims[m] = Simulation(cfg, sc.initial_state(cfg), method=method)
    for s in sims.values():
        for _ in range(3):
            s.step(s.dt)
    best = {m: float("inf") for m in methods}
    for _ in range(3):
        for m, s in sims.items():
            t0 = time.perf_counter()
            for _ in range(5):
                s.step(s.dt)
            best[m] = min(best[m], (time.perf_counter() - t0) / 5)
    for m in methods:
        print(f"{m}: {best[m] * 1e3:.1f} ms/step, {sims[m].n / best[m]:.3g} particle-steps/s, "
              f"ratio {best[m] / best[methods[0]]:.2f}")


if __name__ == "__main__":
    main(sys.argv[1:])
