"""A time step in two kernel launches (three in 2D and 3D), for small N on the CPU (docs/performance.md §2c).

Each `@ti.kernel` call from Python costs 20-50 µs on this machine kind before any work is done (argument
extraction, the launch context, the return values), and a step of `Simulation` makes about 14 of them. At
small N, where the light loops and even the pair passes run serially (core/loops.py), that is most of a
step: Sod with 1000 particles spent ~0.65 ms of its 1.0 ms step in Python. Here the same loops, the `_loops`
functions that the separate kernels also call, are composed into two kernels:

  advance_evaluate  kick-drift (wall crossings counted in `counts`), binning and gather of the reals, ghost
                    generation; then ghost binning, ghost geometry, [the per-cell reach,] density + EOS, ghost
                    state, [gradients and their ghost copies (fallbacks counted in `counts`),] force pass;
                    returns the ghosts needed (more than their capacity: the evaluation is discarded, and
                    after the ghosts grew `evaluate` runs the second half alone)
  finish            second kick with the failure check, the next time step into `dt_next` [and adaptive h];
                    returns the first bad particle or -1

in the same order as the separate kernels, so a fused step gives the same bits as an unfused one (test:
tests/test_neighbours.py::test_fused_step_changes_no_bit). Between the kernels Python only decides what the
separate path decides too: more ghosts than their capacity (grow and generate again, then evaluate).
In 2D and 3D (`split`) `advance_evaluate` is two launches, `advance` then `evaluate`: LLVM took 3x as long to
compile the whole of it as its two halves apart (implosion n = 31, riemann-muscl: 11.3 s against 2.5 + 2.8 s;
riemann at the main job's n = 81: 9.8 -> 6.2 s for a Simulation's kernels, offline cache off), while the
launch it saves is ~50 us of a 13-14 ms step there (n = 81 riemann to t = 0.1, alternating: 13.9 and 14.1 ms
a step, within the noise). In 1D the whole kernel compiles in ~3 s and its one launch less is 10 % of a Sod
step (1000 particles: 0.95 s of stepping against 1.03 s with the split), so 1D keeps it.
What crosses into Python is kept small, since arguments and return values cost too (measured per call: a
kernel with no argument 11 µs, each float argument ~2.5 µs, an i32 return ~6 µs, an f64 return ~14 µs, a
vector argument of 8 floats ~45 µs, each `@ti.data_oriented` object passed as a `ti.template()` argument
~15 µs (Taichi's argument checks go through its slow attribute lookup); a 0-d field read ~5 µs): the
kernels are closures over the particle sets and the step's objects (built again if the ghosts grow), the
cell geometry is set by its own kernel when it changes (for adaptive h only when h crosses a power of
2^(1/8), simulation.py), and the counters accumulate in a field.

Used where the light loops are serial (`light_serial`). Exact sums re-run a pass whose units do not fit
its terms (core/sums.py), a decision the separate kernels take between the passes; here Python checks
the passes' units after the evaluation, in pass order, and if one must change the step is done again from the
state saved at the top of `advance_evaluate` (`saved`, `restore`), the later passes keeping their units: the same
sequence of pass evaluations as the separate kernels, so the same bits. That happens in the first steps
and where the flow changes 16x, not in a step of a settled run.
"""
import taichi as ti

from .particles import field_like


class FusedStep:
    """The kernels over `reals` and `ghosts` (a new FusedStep when the ghosts are replaced)."""

    def __init__(self, *, reals, ghosts, integrator, grid, walls, passes, gradients, check, support, h_max, h_min,
                 counts=None, saved=None, split=False):
        """`split`: `advance_evaluate` as two launches (2D and 3D: the module docstring)."""
        support = float(support)  # the kernel's support in units of h (a compile-time number)
        self.ghosts = ghosts
        # wall crossings, gradient fallbacks: summed over the run (kept when the ghosts grow)
        self.counts = ti.field(ti.i64, shape=2) if counts is None else counts
        self.dt_next = ti.field(float, shape=())
        counts, dt_next = self.counts, self.dt_next
        has_gradients = gradients is not None
        lagged = passes.lagged is not None  # the force pass computes the next step's gradients (core/gradients.py)
        g = grid
        # exact sums: the state at the top of a step (the permuted fields and the counters), for a re-run
        self.saved = saved if saved is not None or not passes.rho_sum.exact else _saved_like(reals)
        keep = self.saved is not None
        saved = self.saved

        @ti.func
        def advance_loops(dt, radius):
            if ti.static(keep):
                _copy_loops(reals.permuted, saved[0], reals.n, integrator.serial)
                for k in ti.static(range(2)):
                    saved[1][k] = counts[k]
            counts[0] += integrator.kick_drift_loops(reals, walls, dt)
            g.bin_loops(reals.x, reals.n, g.cell, g.count, g.start, g.order)
            reals.gather_loops(g.order)
            return walls.generate_loops(reals, ghosts, radius)

        @ti.func
        def evaluate_loops(n, count):
            g.bin_loops(ghosts.x, n, ghosts.cell, g.gcount, g.gstart, ghosts.order)
            g.gather_ghosts_loops(ghosts, n)
            walls.fill_geometry_loops(reals, ghosts, n)
            if ti.static(g.variable_reach):
                g.reach_serial_loops(reals, ghosts, n, support)
            passes.density_loops(reals, ghosts)
            walls.fill_state_loops(reals, ghosts, n)
            if ti.static(has_gradients):
                if ti.static(not lagged):
                    counts[1] += ti.select(count, gradients.run_loops(reals, ghosts), 0)
                walls.fill_gradients_loops(reals, ghosts, n)
            passes.force_loops(reals, ghosts)
            if ti.static(lagged):  # an evaluation thrown away (count False) keeps the reals' gradients
                counts[1] += gradients.commit_loops(reals, count)

        @ti.kernel
        def evaluate(n: ti.i32):
            evaluate_loops(n, True)

        if split:  # two launches: the module docstring
            @ti.kernel
            def advance(dt: float, radius: float) -> ti.i32:
                return advance_loops(dt, radius)

            def advance_evaluate(dt, radius):
                n = advance(dt, radius)
                if n <= ghosts.capacity:
                    evaluate(n)
                return n
        else:
            @ti.kernel
            def advance_evaluate(dt: float, radius: float) -> ti.i32:
                # advance, then evaluate in the same launch; with more ghosts than their capacity the evaluation
                # sees only the first `capacity` of them and is thrown away (Python grows the ghosts and calls
                # `evaluate`); its fallbacks are not counted. The loops stay at the kernel's top level (a loop
                # inside an `if` would not run in parallel).
                n = advance_loops(dt, radius)
                fits = n <= ghosts.capacity
                evaluate_loops(ti.min(n, ghosts.capacity), fits)
                return n

        @ti.kernel
        def finish(dt: float, cfl: float) -> ti.i32:
            bad = integrator.kick_loops(reals, check, dt)
            dt_next[None] = passes.finish_step_loops(reals, integrator, cfl, h_max, h_min)
            return bad

        self.advance_evaluate, self.evaluate, self.finish = advance_evaluate, evaluate, finish
        self.restore = None
        if keep:
            @ti.kernel
            def restore():
                _copy_loops(saved[0], reals.permuted, reals.n, integrator.serial)
                for k in ti.static(range(2)):
                    counts[k] = saved[1][k]

            self.restore = restore


def _saved_like(reals):
    """Fields like reals.permuted (and two counters) to keep a step's starting state in."""
    fields = [field_like(f, f.dtype, shape=reals.n) for f in reals.permuted]
    return fields, ti.field(ti.i64, shape=2)


@ti.func
def _copy_loops(src: ti.template(), dst: ti.template(), n, serial: ti.template()):
    ti.loop_config(serialize=serial)
    for i in range(n):
        for f in ti.static(range(len(src))):
            dst[f][i] = src[f][i]
