"""The CPU tuning choices of core/tuning.py side by side: one scene, one process, the variants alternating in blocks of
5 steps (the minimum block time per step, and its ratio to the first variant). See benchmarks/NOTES.md.

    VARIANTS="skip:WIDE=1,SKIP=1;noskip:WIDE=1,SKIP=0" python benchmarks/ab_tuning.py 315 riemann-muscl:sums=float
    VARIANTS="wide:WIDE=1,SKIP=0;avx2:WIDE=0,SKIP=0" FP=f32 python benchmarks/ab_tuning.py 315 classic:sums=float
    VARIANTS="p1:PADS=force/1;p16:PADS=force/16+gradient/16" python benchmarks/ab_tuning.py 315 riemann
    VARIANTS="coll:COMPACT=1;rows:COMPACT=0" FM=0 THREADS=1 python benchmarks/ab_tuning.py 81 classic riemann

A variant is `name:KEY=VALUE,...` with KEY one of tuning's overrides (WIDE, COMPACT, MIN_REMAINDER: integers; PADS:
loop/multiple joined by +) or SKIP (0/1: the force and gradient passes' skip beyond the support, forced). Each
argument is a method with scene overrides, `method:key=value,...`. Environment: SCENE (default implosion), FP
(f64), FM (fast-math 1/0; default tisph's), THREADS (2), T0 (step to this time first), BLOCKS (4).
"""
import os
import sys

from step_cost import best_step_times, method_and_sets, warmed  # benchmarks/step_cost.py (this folder)
from tisph import backend
from tisph.core import passes, tuning
from tisph.scene import SCENES_DIR, load_scene


def apply(variant):
    """Set tuning's overrides (and the passes' skip) for one variant; "" restores the tuned choices."""
    tuning.WIDE = tuning.COMPACT = tuning.PADS = tuning.MIN_REMAINDER = None
    passes.skip_beyond_support = tuning.skip_beyond_support
    for item in filter(None, variant.split(",")):
        key, value = item.split("=")
        if key == "SKIP":
            passes.skip_beyond_support = lambda method, forced=bool(int(value)): forced
        elif key == "PADS":
            tuning.PADS = {loop: int(m) for loop, m in (x.split("/") for x in value.split("+"))}
        else:
            setattr(tuning, key, int(value))


def main(argv):
    fm = os.environ.get("FM")
    backend.init("cpu", os.environ.get("FP", "f64"), fast_math=None if fm is None else fm == "1",
                 threads=int(os.environ.get("THREADS", "2")))
    sc = load_scene(SCENES_DIR / (os.environ.get("SCENE", "implosion") + ".py"))
    n, t0 = int(argv[0]), float(os.environ.get("T0", "0"))
    variants = [v.split(":", 1) for v in os.environ["VARIANTS"].split(";")]
    sims = {}
    for spec in argv[1:]:
        method, sets = method_and_sets(spec, n)
        for name, variant in variants:
            apply(variant)  # read when the Simulation compiles its passes
            sims[(spec, name)] = warmed(sc, sc.resolve(sets), method, t0)
    apply("")
    best = best_step_times(sims, blocks=int(os.environ.get("BLOCKS", "4")))
    for spec in argv[1:]:
        base = best[(spec, variants[0][0])]
        print(spec, " ".join(f"{name} {best[(spec, name)] * 1e3:.2f} ms ({best[(spec, name)] / base:.3f})"
                             for name, _ in variants), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
