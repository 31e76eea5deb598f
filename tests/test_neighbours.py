"""Grid neighbour search and mirror walls against brute force in 1D, 2D and 3D (docs/design.md §3.3, physics.md §8)."""
import itertools

import numpy as np
import pytest
import taichi as ti

from tisph.core.simulation import Simulation
from support import random_box_state


@ti.data_oriented
class NeighbourProbe:
    """Per particle i: the number of neighbours j != i inside the pair support and the sum of their
    positions, over reals and ghosts, through the production neighbour loop."""

    def __init__(self, sim):
        self.sim, self.dim = sim, sim.dim
        self.count = ti.field(ti.i32, shape=sim.n)
        self.xsum = ti.Vector.field(sim.dim, float, shape=sim.n)

    @ti.func
    def hook(self, si: ti.template(), src: ti.template(), j, acc: ti.template()):
        d = si.x - src.x[j]
        r2 = d.dot(d)
        rs = self.sim.kernel.support * 0.5 * (si.h + src.h[j])
        if r2 < rs * rs and r2 > 0.0:
            acc.n += 1
            acc.xs += src.x[j]

    @ti.kernel
    def run(self, reals: ti.template(), ghosts: ti.template()):
        for i in range(reals.n):
            si = self.sim.passes.view(x=reals.x[i], h=reals.h[i])
            acc = ti.Struct(n=0, xs=ti.Vector.zero(float, self.dim))
            self.sim.grid.for_each_neighbour(si.x, reals, ghosts, self.hook, si, acc)
            self.count[i] = acc.n
            self.xsum[i] = acc.xs


def brute_force(x, h, support, walls_lo, walls_hi):
    """All mirror images (3^dim per particle) of all particles, O(N^2) distance test."""
    n, dim = x.shape
    images, img_h = [x], [h]
    for code in itertools.product((0, 1, 2), repeat=dim):
        if not any(code):
            continue
        y = x.copy()
        for d, c in enumerate(code):
            if c == 1:
                y[:, d] = 2 * walls_lo[d] - x[:, d]
            elif c == 2:
                y[:, d] = 2 * walls_hi[d] - x[:, d]
        images.append(y)
        img_h.append(h)
    pts, hp = np.concatenate(images), np.concatenate(img_h)
    d2 = ((x[:, None, :] - pts[None, :, :]) ** 2).sum(axis=2)
    rs = support * 0.5 * (h[:, None] + hp[None, :])
    mask = (d2 < rs * rs) & (d2 > 0)
    return mask.sum(axis=1), mask.astype(float) @ pts


@pytest.mark.parametrize("dim,n_side", [(1, 60), (2, 14), (3, 7)])
@pytest.mark.parametrize("walls", [False, True])
def test_neighbours_equal_brute_force(cpu64, dim, n_side, walls):
    # Given jittered particles with smoothing lengths varying by +-40 % (so pair supports differ) in a box,
    cfg, state = random_box_state(dim, n_side, seed=dim, walls=walls, h_spread=0.4)
    sim = Simulation(cfg, state)
    # When the production loop visits neighbours (after the cell sort and ghost build of a step),
    probe = NeighbourProbe(sim)
    probe.run(sim.reals, sim.ghosts)
    ident = sim.reals.ident.to_numpy()
    x = sim.reals.x.to_numpy()
    h = sim.reals.h.to_numpy()
    lo, hi = (cfg.box_lo, cfg.box_hi) if walls else ((-1e9,) * dim, (1e9,) * dim)
    cnt, xs = brute_force(x, h, sim.kernel.support, lo, hi)
    # Then every particle has exactly the brute-force neighbour set: same count, same position sum
    # (the sum differs only by summation order: 1e-12 of the sum's magnitude)
    assert np.array_equal(probe.count.to_numpy(), cnt)
    assert np.allclose(probe.xsum.to_numpy(), xs, rtol=0, atol=1e-12 * max(1.0, np.abs(xs).max()))
    # and the cell sort is a permutation of the scene's particles
    assert np.array_equal(np.sort(ident), np.arange(len(ident)))


def test_sort_is_cell_order_and_deterministic(cpu64):
    # Given the same state twice, When both are sorted, Then the memory order is identical and the cells
    # are non-decreasing in memory (particles of a cell are contiguous)
    cfg, state = random_box_state(2, 20, seed=3, walls=True)
    a, b = Simulation(cfg, state), Simulation(cfg, state)
    assert np.array_equal(a.reals.ident.to_numpy(), b.reals.ident.to_numpy())
    cells = a.grid.cell.to_numpy()[a.grid.order.to_numpy()]
    assert np.all(np.diff(cells) >= 0)


@pytest.mark.parametrize("dim,n_side,serial", [(1, 400, True), (2, 32, True), (2, 32, False), (3, 8, True),
                                               (3, 8, False)])
@pytest.mark.parametrize("walls", [False, True])
def test_variable_reach_equals_brute_force(cpu64, monkeypatch, dim, n_side, serial, walls):
    # Given adaptive h (the grid's cells follow the smallest support and each cell searches its own reach),
    # its light loops serial in one launch (small N, core/loops.py) or parallel (own reach, then dilation),
    # and smoothing lengths spread over 6x: 0.5-1.5 x 1.3 dx, and 2-3x in the slab x < 0.2 (a hot core),
    import dataclasses
    import tisph.core.simulation as simulation
    monkeypatch.setattr(simulation, "light_serial", lambda n: serial)
    cfg, state = random_box_state(dim, n_side, seed=10 + dim, walls=walls)
    sim = Simulation(dataclasses.replace(cfg, h_mode="adaptive"), state)
    assert sim.grid.serial == serial
    rng = np.random.default_rng(dim)
    dx = 1.0 / n_side
    h = 1.3 * dx * rng.uniform(0.5, 1.5, sim.n)
    big = sim.reals.x.to_numpy()[:, 0] < 0.2
    h[big] = 1.3 * dx * rng.uniform(2.0, 3.0, big.sum())
    sim.reals.h.from_numpy(h)
    sim.h_max, sim.h_min = float(h.max()), float(h.min())
    sim._neighbours()  # re-bin, ghosts and per-cell reach for these h
    cells = sim.grid.cells_in_use
    occupied = np.diff(sim.grid.start.to_numpy()[:cells + 1]) > 0
    reach = sim.grid.reach_of.to_numpy()[:cells][occupied]
    k_global = int(np.ceil(sim.kernel.support * h.max() / sim.grid.width))
    # When the production loop visits neighbours,
    probe = NeighbourProbe(sim)
    probe.run(sim.reals, sim.ghosts)
    x, h = sim.reals.x.to_numpy(), sim.reals.h.to_numpy()
    lo, hi = (cfg.box_lo, cfg.box_hi) if walls else ((-1e9,) * dim, (1e9,) * dim)
    cnt, xs = brute_force(x, h, sim.kernel.support, lo, hi)
    # Then every particle has exactly the brute-force neighbour set, although (2D; the 3D box is only a few
    # supports wide) some cells search fewer cells than the largest h would need
    assert dim == 3 or reach.min() < k_global
    if dim == 2:  # and next to the hot slab some cells search only about half way to its particles' reach
        nx, ny = (int(v) for v in sim.grid.ncell[None])
        k = sim.grid.cell_k.to_numpy()[:cells].reshape(ny, nx)
        dil = k.copy()
        for y, xc in zip(*np.nonzero(k)):
            r = k[y, xc]
            win = dil[max(y - r, 0):y + r + 1, max(xc - r, 0):xc + r + 1]
            np.maximum(win, r, out=win)
        assert np.any(reach < dil.ravel()[occupied])
    assert np.array_equal(probe.count.to_numpy(), cnt)
    assert np.allclose(probe.xsum.to_numpy(), xs, rtol=0, atol=1e-12 * max(1.0, np.abs(xs).max()))


@pytest.mark.parametrize("dim,h_mode", [(1, "adaptive"), (2, "adaptive"), (2, "constant")])
def test_serial_loops_change_no_bit(cpu64, monkeypatch, dim, h_mode):
    # Given the same walled random state stepped with the light loops and the pair passes serial (small N on
    # the CPU, core/loops.py) and parallel,
    import dataclasses
    import tisph.core.simulation as simulation
    out = {}
    for serial in (True, False):
        monkeypatch.setattr(simulation, "light_serial", lambda n: serial)
        monkeypatch.setattr(simulation, "pair_serial", lambda n, dim: serial)
        cfg, state = random_box_state(dim, 400 if dim == 1 else 20, seed=3, walls=True)
        sim = Simulation(dataclasses.replace(cfg, h_mode=h_mode), state)
        for _ in range(5):
            sim.step(sim.dt)
        out[serial] = sim.state()
    # Then every field is equal bit for bit (no float reduction in either: the time step is an exact min)
    for key in ("x", "v", "u", "rho", "h", "ident"):
        assert np.array_equal(out[True][key], out[False][key]), key


# (2, adaptive, riemann-muscl, float) passed too; left out for the suite's time: the fused float path is the
# first two cases', riemann-muscl's fused passes (gradients, fallbacks) the last case's
@pytest.mark.parametrize("dim,h_mode,method,sums", [(1, "adaptive", "riemann", "float"),
                                                    (2, "constant", "classic", "float"),
                                                    (2, "constant", "riemann", "exact"),
                                                    (2, "adaptive", "riemann-muscl", "exact")])
def test_fused_step_changes_no_bit(cpu64, monkeypatch, dim, h_mode, method, sums):
    # Given the same walled random state stepped with the fused three-launch step (small N on the CPU:
    # core/fused_step.py; with exact sums a step whose pass units change is done again from its saved start)
    # and with the separate kernels, the fused run's ghosts shrunk to capacity 1 after two steps (so that a
    # fused step must grow them and generate them again), and in the exact runs the velocities scaled by 40
    # after three steps (the force terms grow 1600x: their units must change, core/sums.py),
    import dataclasses
    import tisph.core.simulation as simulation
    from tisph.core.particles import GhostParticles
    out = {}
    for fused in (True, False):
        if not fused:
            monkeypatch.setattr(simulation, "FUSE_STEPS", False)
        cfg, state = random_box_state(dim, 300 if dim == 1 else 14, seed=4, walls=True, h_spread=0.2,
                                      method=method)
        sim = Simulation(dataclasses.replace(cfg, h_mode=h_mode, sums=sums), state)
        assert sim.fuse == fused
        for k in range(6):
            if k == 2 and fused:
                sim.ghosts = GhostParticles(sim.dim, 1, sim.extra)
            if k == 3 and sums == "exact":
                sim.reals.v.from_numpy(40.0 * sim.reals.v.to_numpy())
                sim.reals.a.from_numpy(0.0 * sim.reals.a.to_numpy())  # a clean restart of the kicks
            sim.step(min(sim.dt, 1e-4))
        out[fused] = (sim.state(), sim.dt, sim.wall_crossings, sim.n_ghosts, sim.gradient_fallbacks)
    # Then every field, the next time step and the counters are equal, bit for bit
    for key in ("x", "v", "u", "rho", "h", "a", "du", "ident"):
        assert np.array_equal(out[True][0][key], out[False][0][key]), key
    assert out[True][1:] == out[False][1:]


def padded_and_unpadded_states(h_mode, steps=3):
    """(CPU, exact sums; called in a subprocess after backend.init) the states of a walled random 2D
    riemann-muscl run (density, gradient and force passes) after `steps` steps with the candidate rows padded
    (core/tuning.lane_pad, forced here with tuning.PADS to 8 / 16 / 16 lanes: multiples of every vector width
    and interleave a CPU's pair loop uses, AVX-512 and AVX2 alike) and without."""
    import dataclasses
    from tisph.core import tuning
    from tisph.core.simulation import Simulation
    from support import random_box_state
    pads = dict(density=8, gradient=16, force=16)
    out, saved, compact = {}, tuning.PADS, tuning.COMPACT
    tuning.COMPACT = False  # the candidate rows (for_each_candidate), where the padding applies
    try:
        for pad in (True, False):
            tuning.PADS = pads if pad else dict(density=1, gradient=1, force=1)
            cfg, state = random_box_state(2, 16, seed=7, walls=True, h_spread=0.2, method="riemann-muscl")
            sim = Simulation(dataclasses.replace(cfg, sums="exact", h_mode=h_mode), state)
            want = (8, 16, 16) if pad else (1, 1, 1)
            assert (sim.passes.pad, sim.gradients.pad, sim.passes.force_pad) == want
            for _ in range(steps):
                sim.step(sim.dt)
            out[pad] = sim.state()
    finally:
        tuning.PADS, tuning.COMPACT = saved, compact
    return out


@pytest.mark.parametrize("fp,h_mode", [("f32", "constant"), ("f64", "adaptive"), ("f64", "constant")])
def test_padding_lanes_change_no_bit(fp, h_mode):
    # Given a walled random 2D state with riemann-muscl and exact sums on the CPU, in f32 or f64 with constant h
    # or in f64 with adaptive h (where the pair loops pad each candidate row to the vector width with lanes placed
    # 1000 box lengths away), stepped 3 times with and without the padding, in a process with IEEE arithmetic
    # (the exact sums' setting),
    from support import differing_fields
    rc, err, differ = differing_fields(fp, "test_neighbours", f"padded_and_unpadded_states('{h_mode}')",
                                       [(True, False)])
    assert rc == 0, err
    # Then every field is equal bit for bit: a padding lane's terms are exact zeros (the kernel and its gradient
    # are 0 that far, the support test skips it) and exact sums do not depend on how many zeros they add.
    assert differ == [], differ


def collected_and_candidate_states(dim, h_mode, names, steps=3):
    """(CPU, exact sums; called in a subprocess after backend.init) a walled random riemann-muscl run (density,
    gradient and force passes) stepped `steps` times in each way of `names`: "collected" (the pairs collected
    first with the default buffer, CellGrid.for_each_pair, and the first collecting pass's pairs replayed by the
    later ones, core/pair_list.py), "buffer 3" (collected with a buffer of 3: emptied and refilled many times per
    particle), "list full" (a pair list with about one slot: too small for any step, so every pass walks), "rows"
    (the branch-free candidate rows, for_each_candidate): {name: state}."""
    import dataclasses
    from tisph.core import pair_list, simulation, tuning
    from tisph.core.neighbours import CellGrid
    from tisph.core.simulation import Simulation
    from support import random_box_state
    out, compact, size = {}, tuning.COMPACT, CellGrid.PAIR_BUFFER
    listed, growth = simulation.PAIR_LIST, pair_list.GROWTH
    try:
        ways = {"collected": (True, size, True, growth), "buffer 3": (True, 3, True, growth),
                "list full": (True, size, True, 1e-9),
                "rows": (False, size, True, growth)}
        for name in names:
            on, buf, simulation.PAIR_LIST, pair_list.GROWTH = ways[name]
            tuning.COMPACT, CellGrid.PAIR_BUFFER = on, buf
            cfg, state = random_box_state(dim, {1: 200, 2: 16, 3: 7}[dim], seed=11, walls=True, h_spread=0.2,
                                          method="riemann-muscl")
            sim = Simulation(dataclasses.replace(cfg, sums="exact", h_mode=h_mode), state)
            assert sim.passes.compact == sim.gradients.compact == on  # forced, whatever N
            # a list where two passes or more collect (here always), valid unless it has one slot
            assert (sim.pairs is not None) == (on and simulation.PAIR_LIST)
            for _ in range(steps):
                sim.step(sim.dt)
            if sim.pairs is not None:
                assert int(sim.pairs.valid[None]) == (name != "list full")
            out[name] = sim.state()
    finally:
        tuning.COMPACT, CellGrid.PAIR_BUFFER = compact, size
        simulation.PAIR_LIST, pair_list.GROWTH = listed, growth
    return out


@pytest.mark.parametrize("dim,fp,h_mode,names", [
    (2, "f64", "constant", ("collected", "buffer 3", "list full", "rows")),
    (2, "f64", "adaptive", ("collected", "rows")),
    (3, "f64", "constant", ("collected", "rows"))])
def test_collecting_the_pairs_first_changes_no_bit(dim, fp, h_mode, names):
    # Given a walled random state with riemann-muscl and exact sums on the CPU (2D or 3D, f64, constant or
    # adaptive h; 1D and f32 passed too when written, left out to keep the suite's time), stepped 3 times with
    # the pairs inside the support collected into a buffer before the pair hooks run (the CPU's path), in 2D
    # at constant h also with a buffer of only 3 (so the walk stops and resumes every third pair; the cursor's
    # logic is the same in 3D and with adaptive h, left out there for the suite's time), and with the hooks run
    # on every candidate of the rows; in 2D at constant h also with a pair list too small to hold a step's
    # pairs (every pass then walks its own rows, as without a list); in a process with IEEE arithmetic,
    from support import differing_fields
    rc, err, differ = differing_fields(fp, "test_neighbours",
                                       f"collected_and_candidate_states({dim}, '{h_mode}', {names!r})",
                                       [("collected", other) for other in names[1:]])
    assert rc == 0, err
    # Then every field is equal bit for bit in all of them: the collection keeps every candidate the kernel does
    # not zero (its test is a hair wider than the support), nothing is capped by the buffer, a replayed pass gets
    # the recording pass's pairs in the walk's order (and walks where the list is too small), and exact sums do
    # not depend on the order or on the zeros left out.
    assert differ == [], differ


@pytest.mark.parametrize("dim,walls", [(1, (True,)), (2, (True, False)), (2, (True, True)), (3, (True, False, True))])
def test_ghost_count_in_numpy_is_the_kernels(cpu64, dim, walls):
    # Given random positions in a box with mirror walls on some axes and a radius of a fifth of the box,
    from tisph.core.box import Box
    from tisph.core.particles import GhostParticles, RealParticles
    from tisph.core.walls import MirrorWalls
    rng = np.random.default_rng(7 + dim)
    x = rng.uniform(0.0, 1.0, (300, dim))
    reals, ghosts = RealParticles(dim, len(x)), GhostParticles(dim, 1)
    reals.x.from_numpy(x)
    walls_ = MirrorWalls(Box((0.0,) * dim, (1.0,) * dim, walls), 2.0)
    # When the ghosts are counted in NumPy (what sizes a Simulation's first ghost set, before any kernel is
    # compiled for it) and by the generating kernel (which counts past its capacity of 1), with smoothing lengths
    # whose reach passes the radius everywhere (the radius alone decides) and with a spread of them (each
    # particle's reach decides, walls.py "Which ghosts"),
    # Then both give the same number (the same rule: nearer than the radius, and the reach, to each wall of an
    # image's code)
    for h in (np.ones(len(x)), rng.uniform(0.02, 0.1, len(x))):
        reals.h.from_numpy(h)
        assert walls_.count_np(x, h, 0.2) == walls_.generate(reals, ghosts, 0.2) > 0


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_ghosts_left_out_by_reach_have_no_real_within_support(cpu64, dim):
    # Given a walled box whose particles have a large h in the middle and a small one near the walls (Sedov's
    # hot core: the largest support, the radius every particle's ghosts were made within before, is 4x the
    # walls'), and a few large-h particles next to one wall too,
    from tisph.core.box import Box
    from tisph.core.particles import GhostParticles, RealParticles
    from tisph.core.walls import MirrorWalls
    rng = np.random.default_rng(11 + dim)
    x = rng.uniform(0.0, 1.0, (400, dim))
    h = np.where(np.linalg.norm(x - 0.5, axis=1) < 0.2, 0.12, 0.03)
    h[:3] = 0.12
    x[:3, 0] = [0.01, 0.05, 0.1]
    support, radius = 2.0, 2.0 * h.max()
    sets = {}
    walls_ = MirrorWalls(Box((0.0,) * dim, (1.0,) * dim, (True,) * dim), support)
    for rule, h_rule in (("radius", np.full(len(x), 10.0)), ("reach", h)):  # h = 10: reach past the radius
        reals, ghosts = RealParticles(dim, len(x)), GhostParticles(dim, 4000)
        reals.x.from_numpy(x)
        reals.h.from_numpy(h_rule)
        n = walls_.generate(reals, ghosts, radius)
        sets[rule] = {(int(s_), tuple(f)) : g for s_, f, g in zip(ghosts.src.to_numpy()[:n], ghosts.flip.to_numpy()[:n],
                                                                 ghosts.x.to_numpy()[:n].reshape(n, dim))}
    # When the ghosts are made by the radius alone and by each particle's reach (walls.py, "Which ghosts"),
    kept, every = sets["reach"], sets["radius"]
    # Then the reach keeps a subset, and fewer,
    assert set(kept) <= set(every) and len(kept) < len(every)
    # and no ghost it leaves out has a real within the pair passes' reach of it, support x (h_i + h_j) / 2, even
    # a hair wide (passes.may_interact): the passes' sums have the same terms
    for (src, flip), g in every.items():
        if (src, flip) not in kept:
            r = np.linalg.norm(x - g, axis=1)
            assert np.all(r >= support * 0.5 * (h + h[src]) * (1 + 1e-6)), (src, flip)


def test_first_ghost_set_fits_the_initial_ghosts(cpu64):
    # Given the implosion's walled quarter box (its step kernels compiled for the ghost set in use),
    from tisph.scene import SCENES_DIR, load_scene
    sc = load_scene(SCENES_DIR / "implosion.py")
    cfg = sc.resolve([("n", 21)])
    sim = Simulation(cfg, sc.initial_state(cfg))
    # When it is built (primed: the first evaluation), Then its first ghost set, sized from the NumPy count,
    # held every ghost: it was not grown (a grown set compiled the step's kernels a second time) and holds
    # twice the initial ghosts, so that it still fits as the gas near the walls compresses
    assert sim.ghosts.capacity == 2 * sim.n_ghosts + 64
