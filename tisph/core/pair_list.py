"""The pairs of one step, kept by the first pass that collects them and replayed by the later ones.

On the CPU (from 4000 particles) the pair passes collect the pairs inside the support before running their hooks
(CellGrid.for_each_pair, core/tuning.compact_pairs). That walk (the cell rows, the support test of every
candidate, the buffer) is about 40 % of a force pass (implosion n = 315, riemann: 21 of 51 ms with the hook
replaced by one load and add; benchmarks/NOTES.md, nineteenth session). Within a step the positions and h do
not change between the passes, so every collecting pass keeps the same pairs in the same order. Here the first
(the density pass) stores what its walk keeps ("record") and the later ones (the gradient pass of a
second-order method, the force pass) read it back ("replay"): the same pairs in the same order, so with IEEE
arithmetic (exact sums) the same bits, without their walks. (With fast-math, LLVM may contract the replayed
passes' arithmetic differently: the same to round-off, not always to the bit.) Implosion n = 315, a step:
riemann 84.9 -> 74.1 ms, classic 70.7 -> 61.5, riemann-muscl 147.5 -> 125.4.

Layout, rebuilt every step before the recording pass (`prepare_loops`): particle i owns the slots
off[i] ... off[i + 1] - 1 of `idx`, as many as its walk has candidates (`candidates`: an upper bound of what it
keeps, so a particle's slots never overflow); the recording pass writes its kept reals, then its kept ghosts
there and their numbers into kept[i]. If the slots of all particles together exceed the capacity (a run whose
neighbour counts grew past it), the list is marked invalid for the step and every pass walks as before: slower,
never different. Gather only: each particle writes its own slots.
"""
import taichi as ti


@ti.data_oriented
class PairList:
    def __init__(self, grid, n_real, capacity, serial=False):
        self.grid = grid
        self.n_real = int(n_real)
        self.capacity = int(capacity)
        self.serial = bool(serial)
        self.off = ti.field(ti.i32, shape=self.n_real + 1)     # i's slots: off[i] ... off[i + 1] - 1
        self.kept = ti.Vector.field(2, ti.i32, shape=self.n_real)  # i's kept reals, kept ghosts
        self.idx = ti.field(ti.i32, shape=max(self.capacity, 1))
        self.valid = ti.field(ti.i32, shape=())   # 1: this step's pairs fit (record stores, replay reads)
        self.slots = ti.field(ti.i64, shape=())   # the slots this step needed (all candidates)

    @ti.func
    def prepare_loops(self, reals: ti.template()):
        """Each particle's slots from its candidate count (after the binning of reals and ghosts), and `valid`."""
        ti.loop_config(serialize=self.serial)
        for i in range(reals.n):
            self.off[i + 1] = self.candidates(reals.x[i])
        ti.loop_config(serialize=True)
        for _ in range(1):
            total = ti.i64(0)
            self.off[0] = 0
            for i in range(reals.n):
                total += ti.cast(self.off[i + 1], ti.i64)
                self.off[i + 1] = ti.cast(ti.min(total, ti.i64(2147483647)), ti.i32)
            self.slots[None] = total
            self.valid[None] = ti.select(total <= self.capacity, 1, 0)

    @ti.func
    def candidates(self, xi):
        """The number of candidates (reals and ghosts) of CellGrid.for_each_pair's walk around xi: the lengths of
        the rows it takes (CellGrid.for_each_row, the same rows), an upper bound of the pairs it keeps."""
        total = 0
        self.grid.for_each_row(xi, None, None, self._row_length, None, total)
        return total

    @ti.func
    def _row_length(self, si: ti.template(), src: ti.template(), s0, s1, acc: ti.template()):
        acc += s1 - s0


# a walk's candidates per kept pair, (constant h, adaptive h): constant h 2D 1.8-1.9 (implosion n = 101: 85-118 slots a
# particle), 3D about 3 (the rows of 5 x 5 cells of R/2 cover 15.6 R^3 around the ball's 4.2 R^3). Adaptive h (variable
# reach: cells sized for the smallest support) more, growing with the run's spread of h: Noh 100^2 118 -> 355 slots
# against 62 pairs a particle by t = 0.6 (5.7), Sedov 104^2 to 256 against 45 (5.7), Sedov 3D n = 20 to 422 against
# 56 (7.5)
CANDIDATES_PER_PAIR = {1: (2.0, 6.0), 2: (2.0, 6.0), 3: (4.0, 9.0)}
GROWTH = 1.5               # room for denser neighbourhoods (the implosion's slots grow 1.38x to t = 0.6 at n = 101)
MAX_SLOTS = 1 << 28        # at most 1 GiB of slots: a run that would need more gets no list (its passes walk)


def pair_list_capacity(box, n_real, radius, variable_reach=False):
    """Slots for a run of n_real particles with support `radius` in `box`: GROWTH x CANDIDATES_PER_PAIR x the pairs of
    a uniform neighbourhood, n_real / volume x the ball's volume (2D at the implosion's h: ~143 slots, 0.57 kB a
    particle; Noh 100^2: ~570, 2.3 kB; Sedov 3D: ~780, 3.1 kB)."""
    import math
    dim = box.dim
    volume = math.prod(float(h) - float(l) for l, h in zip(box.lo, box.hi))
    ball = {1: 2.0 * radius, 2: math.pi * radius ** 2, 3: 4.0 / 3.0 * math.pi * radius ** 3}[dim]
    per_particle = n_real / volume * ball * CANDIDATES_PER_PAIR[dim][1 if variable_reach else 0]
    return int(math.ceil(GROWTH * per_particle * n_real))
