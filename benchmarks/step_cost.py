"""Cost of one step per method, in one process (ratios are what this measures; see benchmarks/NOTES.md).

    python benchmarks/step_cost.py 315 riemann riemann-muscl     # implosion quarter box, n = 315 (~1e5)
    python benchmarks/step_cost.py 201 riemann@gaussian riemann@gaussian-tc   # method@kernel
    python benchmarks/step_cost.py --fast-math off 81 riemann+float riemann+exact  # method+sums (core/sums.py)
    python benchmarks/step_cost.py --fast-math off --profile 321 riemann+exact   # and the time of each kernel
    python benchmarks/step_cost.py 315 riemann riemann-muscl riemann-muscl:gradients=pass   # method:key=value,...

fast-math is one setting per process (tisph's default unless --fast-math on|off): compare float sums with
fast-math (the default elsewhere) against exact sums without it (the implosion's default) in two runs.

After 3 warm-up steps, the minimum over 3 blocks of 5 steps, the methods alternating; the first is the base.
--profile: Taichi's kernel profiler over those blocks, each method's kernels by total time (a pass's kernel
is named after its Python function: force, density, run = the gradient pass, advance_evaluate = the fused
step of small N; the profiler adds a synchronisation per launch, so its step times are a little longer).
"""
import sys
import time

from tisph import backend
from tisph.core.simulation import Simulation
from tisph.scene import SCENES_DIR, load_scene


def _sets(kv):
    """`key=value,...` -> [(key, value), ...] for sc.resolve."""
    return [tuple(a.split("=", 1)) for a in kv.split(",") if a]


def method_and_sets(spec, n):
    """`method:key=value,...` -> (method, the scene overrides with n and a far t_end) for sc.resolve."""
    method, _, kv = spec.partition(":")
    return method, [("n", n), ("t_end", 10.0)] + _sets(kv)


def warmed(sc, cfg, method, t0=0.0, warm=2):
    """A Simulation of scene `sc` with `cfg` and `method`, stepped to t0 and then `warm` more steps (compiles)."""
    s = Simulation(cfg, sc.initial_state(cfg), method=method)
    while s.t < t0:
        s.step(s.dt)
    for _ in range(warm):
        s.step(s.dt)
    return s


def best_step_times(sims, blocks, steps=5):
    """{name: seconds per step}: the minimum over `blocks` blocks of `steps` steps, the simulations of `sims`
    (name -> Simulation) alternating block by block."""
    best = {m: float("inf") for m in sims}
    for _ in range(blocks):
        for m, s in sims.items():
            t0 = time.perf_counter()
            for _ in range(steps):
                s.step(s.dt)
            best[m] = min(best[m], (time.perf_counter() - t0) / steps)
    return best


def main(argv):
    fast_math, profile = None, False
    if argv[:1] == ["--fast-math"]:
        fast_math, argv = {"on": True, "off": False}[argv[1]], argv[2:]
    if argv[:1] == ["--profile"]:
        profile, argv = True, argv[1:]
    n, methods = int(argv[0]), argv[1:] or ["riemann", "riemann-muscl"]
    info = backend.init("cpu", "f64", fast_math=fast_math, kernel_profiler=profile)
    print(f"fast_math={info['fast_math']}")
    sc = load_scene(SCENES_DIR / "implosion.py")
    sims = {}
    for m in methods:
        spec, _, kv = m.partition(":")
        m_k, _, sums = spec.partition("+")
        method, _, kernel = m_k.partition("@")
        cfg = sc.resolve([("n", n), ("t_end", 1.0)] + ([("kernel", kernel)] if kernel else [])
                         + ([("sums", sums)] if sums else []) + _sets(kv))
        sims[m] = Simulation(cfg, sc.initial_state(cfg), method=method)
    for s in sims.values():
        for _ in range(3):
            s.step(s.dt)
    if profile:
        import taichi as ti
        for m in methods:  # one method at a time, so that each table holds its own kernels only
            ti.profiler.clear_kernel_profiler_info()
            best_step_times({m: sims[m]}, blocks=3)
            print(f"--- {m}: kernels over 15 steps")
            ti.profiler.print_kernel_profiler_info("count")
    best = best_step_times(sims, blocks=3)
    for m in methods:
        print(f"{m}: {best[m] * 1e3:.1f} ms/step, {sims[m].n / best[m]:.3g} particle-steps/s, "
              f"ratio {best[m] / best[methods[0]]:.2f}")


if __name__ == "__main__":
    main(sys.argv[1:])
