"""Neighbour search by grid binning (docs/design.md §3.3), exact and dimension-generic.

Every step: count particles per cell (cell width >= half the largest kernel support), exclusive scan, and reorder
the real particles physically into cell order (3-14x faster pair loops than an unsorted order,
docs/performance.md §2). Ghosts are binned the same way into their own ranges. No per-cell capacity, no neighbour
cap, nothing truncated. Counting uses integer atomics (order-independent); the scan and the scatter are
serial, so the order inside a cell is the previous memory order and runs are bitwise deterministic. Taichi's
PrefixSumExecutor does not run on ti.cpu (docs/design.md §2.1); the serial scan over cells costs ~1 % of a step.

A pair loop calls `for_each_neighbour(xi, reals, ghosts, hook, si, acc)`: for each cell row along axis 0
((2 reach + 1)^(dim-1) rows, each a contiguous index range of the at most 2 reach + 1 cells that the ball of
radius reach cells around the particle touches) it calls `hook(si, src, j, acc)` for every candidate j of
both sets; `hook` does the distance test (branch-free) and accumulates into `acc`. The pair passes call
`for_each_candidate`, the same loop whose rows may be padded to the CPU's vector block (core/tuning.lane_pad:
on AVX-512 in f32 and f64 with adaptive h, on AVX2 the force and gradient loops; the hook gets a `valid` flag
and takes the position from `candidate_x`). On the CPU from 4000 particles (core/tuning.compact_pairs) the density,
gradient and force passes call `for_each_pair` instead: a cheap test walks the same
rows and keeps the pairs inside the support in a small local buffer, and the costly hook then runs over the
buffer, on about half the candidates and in one long loop (docs/performance.md §2g).
The first of them in a step (the density pass) stores what it keeps and the later ones replay it instead of
walking (`for_each_listed_pair`, core/pair_list.py).

Adaptive h (`variable_reach`, every dimension): the cells are sized for the smallest support and every cell has its
own reach, an exact bound from the supports of the particles around it (core/reach.py, docs/performance.md §2a),
so the candidates follow the local h instead of the largest h anywhere.
"""
import math

import numpy as np
import taichi as ti

from . import tuning
from .pair_walk import PairWalk
from .reach import VariableReach


@ti.data_oriented
class CellGrid(VariableReach, PairWalk):
    REACH = 2  # cells per support radius: the search covers +-REACH cells per axis (see set_support)

    def __init__(self, box, n_real, max_cells, reach=None, variable_reach=False, serial=False):
        """Cells over `box` (a core.box.Box) plus one support beyond it, for n_real particles; `variable_reach`:
        each cell searches its own number of cells (adaptive h, see update_reach); `serial`: the binning's
        light loops run serially (small N on the CPU, core/loops.py)."""
        self.serial = serial
        self.reach = int(reach if reach is not None else self.REACH)
        self.dim = dim = box.dim
        self.box_lo = np.asarray(box.lo, float)
        self.box_hi = np.asarray(box.hi, float)
        self.n_real = n_real
        self.max_cells = int(max_cells)
        # where a padding lane (for_each_candidate, valid False) is put by candidate_x: 1000 box lengths away,
        # far beyond any support, and finite in f32 (squares ~1e6 L^2)
        self.far = 1e3 * float(max(self.box_hi - self.box_lo))
        # floats before ints: on Vulkan (lavapipe, Taichi 1.7.4) an f64 0-d field declared after a 0-d i32
        # vector overlapped that vector's second component (the low word of inv_width landed in ncell[1])
        self.lo = ti.Vector.field(dim, float, shape=())     # lower corner of the cell grid
        self.inv_width = ti.field(float, shape=())           # 1 / cell width (same on every axis)
        self.ncell = ti.Vector.field(dim, ti.i32, shape=())  # cells per axis in use
        self.count = ti.field(ti.i32, shape=self.max_cells)
        self.start = ti.field(ti.i32, shape=self.max_cells + 1)   # reals of cell c: [start[c], start[c+1])
        self.gcount = ti.field(ti.i32, shape=self.max_cells)
        self.gstart = ti.field(ti.i32, shape=self.max_cells + 1)  # ghosts of cell c
        self.cell = ti.field(ti.i32, shape=n_real)    # cell of each real particle
        self.order = ti.field(ti.i32, shape=n_real)   # order[k] = particle that goes to slot k
        self.width = None
        self.cells_in_use = None
        # variable reach (adaptive h): cells sized for the smallest support, each searching as far as the
        # largest h that can reach it needs (update_reach); constant h compiles the fixed-reach loop
        self.variable_reach = bool(variable_reach)
        if self.variable_reach:
            self.cell_k = ti.field(ti.i32, shape=self.max_cells)    # ceil(support * max h in cell / width)
            self.reach_of = ti.field(ti.i32, shape=self.max_cells)  # cells searched per axis around cell c
            self._tmp = [ti.field(ti.i32, shape=self.max_cells) for _ in range(2)]
            # the dilation's stages, axis by axis: cell_k -> _tmp[0] -> _tmp[1] -> _tmp[0] ...
            self._stages = [self.cell_k] + self._tmp

    def set_support(self, radius, width=None):
        """Choose cells of width >= radius / reach covering the box plus `radius` beyond each wall (ghosts
        live there), so that every neighbour within `radius` lies within `reach` cells along each axis. With
        reach 2 the (2 reach + 1)^dim cells searched cover 6.25 R^2 (2D) and 15.6 R^3 (3D) against 9 R^2 and
        27 R^3 for cells of width R: 1.4x and 1.7x fewer candidates per neighbour (docs/performance.md §2).
        If that needs more than max_cells, the cells get wider (slower, still exact). `width` (variable reach
        only): cells of that width instead, covering the box plus `radius` (the largest support)."""
        lo, n, inv_width = self.geometry(radius, width)
        self._set_geometry(np.asarray(lo, np.float64), np.asarray(n, np.int32), inv_width)

    def geometry(self, radius, width=None):
        """set_support's cells without setting them: (lower corner, cells per axis, 1 / width) as Python
        numbers (float64 arithmetic, axis by axis); records `width` and `cells_in_use`."""
        lo = [float(b) - radius for b in self.box_lo]
        ext = [(float(h) - float(b)) + 2.0 * radius for b, h in zip(self.box_lo, self.box_hi)]
        width = float(radius) / self.reach if width is None else float(width)
        while True:
            n = [max(1, math.floor(e / width * (1.0 - 1e-12))) for e in ext]
            if math.prod(n) <= self.max_cells:
                break
            width *= 1.05
        width = max(e / k for e, k in zip(ext, n))  # every cell at least `radius / reach` wide along every axis
        self.width, self.cells_in_use = width, math.prod(n)
        return lo, n, 1.0 / width

    @ti.kernel
    def _set_geometry(self, lo: ti.types.ndarray(), n: ti.types.ndarray(), inv_width: float):
        for d in ti.static(range(self.dim)):
            self.lo[None][d] = lo[d]
            self.ncell[None][d] = n[d]
        self.inv_width[None] = inv_width

    @ti.func
    def cell_coords(self, x):
        c = ti.Vector.zero(ti.i32, self.dim)
        for d in ti.static(range(self.dim)):
            k = ti.cast(ti.floor((x[d] - self.lo[None][d]) * self.inv_width[None]), ti.i32)
            c[d] = ti.min(ti.max(k, 0), self.ncell[None][d] - 1)
        return c

    @ti.func
    def flat(self, c):
        idx = 0
        for d in ti.static(range(self.dim - 1, -1, -1)):  # axis 0 fastest: rows along axis 0 are contiguous
            idx = idx * self.ncell[None][d] + c[d]
        return idx

    @ti.kernel
    def _bin(self, xs: ti.template(), n: ti.i32, cell: ti.template(), count: ti.template(),
             start: ti.template(), order: ti.template()):
        self.bin_loops(xs, n, cell, count, start, order)

    @ti.func
    def bin_loops(self, xs: ti.template(), n, cell: ti.template(), count: ti.template(), start: ti.template(),
                  order: ti.template()):
        """Count particles per cell, exclusive scan into `start`, and the (serial, stable) scatter into `order`."""
        ncells = self._ncells()
        ti.loop_config(serialize=self.serial)
        for c in range(ncells):
            count[c] = 0
        ti.loop_config(serialize=self.serial)
        for i in range(n):
            c = self.flat(self.cell_coords(xs[i]))
            cell[i] = c
            ti.atomic_add(count[c], 1)
        ti.loop_config(serialize=True)
        for c in range(ncells + 1):
            if c == 0:
                start[0] = 0
            else:
                start[c] = start[c - 1] + count[c - 1]
        ti.loop_config(serialize=self.serial)
        for c in range(ncells):
            count[c] = 0
        ti.loop_config(serialize=True)
        for i in range(n):
            c = cell[i]
            order[start[c] + count[c]] = i
            count[c] += 1

    def sort_reals(self, reals):
        """Bin the real particles and reorder all their state into cell order."""
        self._bin(reals.x, self.n_real, self.cell, self.count, self.start, self.order)
        reals.gather(self.order)

    def sort_ghosts(self, ghosts, n_ghosts):
        """Bin ghosts (positions in ghosts.x) and reorder their (src, flip) into cell order."""
        self._bin(ghosts.x, n_ghosts, ghosts.cell, self.gcount, self.gstart, ghosts.order)
        self._gather_ghosts(ghosts, n_ghosts)

    @ti.kernel
    def _gather_ghosts(self, g: ti.template(), n: ti.i32):
        self.gather_ghosts_loops(g, n)

    @ti.func
    def gather_ghosts_loops(self, g: ti.template(), n):
        ti.loop_config(serialize=self.serial)
        for k in range(n):
            g.src_tmp[k] = g.src[g.order[k]]
            g.flip_tmp[k] = g.flip[g.order[k]]
        ti.loop_config(serialize=self.serial)
        for k in range(n):
            g.src[k] = g.src_tmp[k]
            g.flip[k] = g.flip_tmp[k]

    @ti.func
    def _ncells(self):
        ncells = 1
        for d in ti.static(range(self.dim)):
            ncells *= self.ncell[None][d]
        return ncells

    @ti.func
    def unflat(self, idx):
        c = ti.Vector.zero(ti.i32, self.dim)
        rem = idx
        for d in ti.static(range(self.dim)):  # axis 0 fastest (flat's order)
            c[d] = rem % self.ncell[None][d]
            rem = rem // self.ncell[None][d]
        return c

    # ------------------------------------------------------------------ the neighbour loop
    @ti.func
    def for_each_candidate(self, xi, reals: ti.template(), ghosts: ti.template(), hook: ti.template(),
                           si: ti.template(), acc: ti.template(), pad: ti.template()):
        """for_each_neighbour with each row's index range rounded up to a multiple of `pad` (a static power of
        two, 1: none; lane_pad) where its remainder is at least tuning.min_padded_remainder(pad) (shorter
        remainders run as they are): hook(si, src, j, valid, acc) for the candidates j and the padding ones (valid
        False: the hook must make them contribute exactly 0, e.g. at `candidate_x`). A row's padding never
        runs past the set's last particle."""
        self._cells(xi, reals, ghosts, hook, si, acc, True, pad)

    @ti.func
    def for_each_neighbour(self, xi, reals: ti.template(), ghosts: ti.template(), hook: ti.template(),
                           si: ti.template(), acc: ti.template()):
        """hook(si, src, j, acc) for every real and ghost j in the (2 reach + 1)^dim cells around xi, row by row
        (a row: 2 reach + 1 cells along axis 0, one contiguous index range; from row to row the last axis
        varies fastest). The rows are a run-time loop, so each hook is compiled twice (reals, ghosts), not twice
        per row (unrolled, 3D's 25 rows made 50 inlined copies of the force pass; compile times in
        benchmarks/NOTES.md, "Exact (order-independent) sums and the run-time row loop"). With variable reach
        the reach is the cell's own (update_reach), a run-time number; otherwise the compile-time REACH."""
        self._cells(xi, reals, ghosts, hook, si, acc, False, 1)

    @ti.func
    def for_each_row(self, xi, reals: ti.template(), ghosts: ti.template(), hook: ti.template(),
                     si: ti.template(), acc: ti.template()):
        """hook(si, src, s0, s1, acc) once per non-empty row of for_each_neighbour, [s0, s1) its contiguous index
        range in src: for a caller that walks the range itself (the pixel gather's lanes, render/grid.py)."""
        self._cells(xi, reals, ghosts, hook, si, acc, False, 0)

    @ti.func
    def _row_cells(self, u, c, reach, x0, x1, r):
        """[c0, c1): the flat indices of the cells of row number r (0 <= r < (2 reach + 1)^(dim-1), the last axis
        fastest) around cell c that the ball of the particle at u (cell units) touches (`_ball_range`); c0 = c1 = 0
        for a row outside the grid or the ball. A set's candidates in it are start[c0] ... start[c1] - 1."""
        n = self.ncell[None]
        row = c
        row[0] = 0  # flat(row) + x0 ... flat(row) + x1 is the row's cell range
        inside = True
        rem = r
        for e in ti.static(range(self.dim - 1)):
            d = ti.static(self.dim - 1 - e)
            row[d] = c[d] + rem % (2 * reach + 1) - reach
            rem = rem // (2 * reach + 1)
            if row[d] < 0 or row[d] >= n[d]:
                inside = False
        a0, a1 = self._ball_range(u, row, reach, x0, x1, n)
        c0, c1 = 0, 0
        if inside and a0 <= a1:
            base = self.flat(row)
            c0, c1 = base + a0, base + a1 + 1
        return c0, c1

    @ti.func
    def candidate_x(self, xi, src: ti.template(), j, valid):
        """x_j, or for a padding lane (valid False) a point `far` from xi, where every kernel term is 0."""
        return ti.select(valid, src.x[j], xi + self.far)

    @ti.func
    def _cells(self, xi, reals: ti.template(), ghosts: ti.template(), hook: ti.template(), si: ti.template(),
               acc: ti.template(), masked: ti.template(), pad: ti.template()):
        c = self.cell_coords(xi)
        if ti.static(self.variable_reach):
            self._rows(xi, c, self.reach_of[self.flat(c)], reals, ghosts, hook, si, acc, masked, pad)
        else:
            self._rows(xi, c, ti.static(self.reach), reals, ghosts, hook, si, acc, masked, pad)

    @ti.func
    def _rows(self, xi, c, reach, reals: ti.template(), ghosts: ti.template(), hook: ti.template(),
              si: ti.template(), acc: ti.template(), masked: ti.template(), pad: ti.template()):
        """The (2 reach + 1)^(dim-1) rows around cell c (their cells within the ball: `_row_cells`, the last axis
        fastest). Each row's range of reals, then of ghosts, rounded up to `pad`
        (> 1; see for_each_candidate) but not past the set's end (start[ncells]); pad 0 (for_each_row) hands the
        hook the row's range itself."""
        n = self.ncell[None]
        ncells = self._ncells() if ti.static(pad > 1) else 0
        x0 = ti.max(c[0] - reach, 0)
        x1 = ti.min(c[0] + reach, n[0] - 1)
        u = (xi - self.lo[None]) * self.inv_width[None]  # xi in cell units (binning: cell = floor(u))
        rows = 1
        for _ in ti.static(range(self.dim - 1)):
            rows *= 2 * reach + 1
        for r in range(rows):
            c0, c1 = self._row_cells(u, c, reach, x0, x1, r)
            if c0 < c1:
                for src, start in ti.static(((reals, self.start), (ghosts, self.gstart))):
                    s0, s1 = start[c0], start[c1]
                    if ti.static(pad == 0):  # for_each_row: the caller walks the range itself
                        if s0 < s1:
                            hook(si, src, s0, s1, acc)
                    else:
                        end = s1
                        if ti.static(pad > 1):  # a remainder padded to a whole vector block, unless it is short
                            rem = (s1 - s0) & (pad - 1)
                            if rem >= ti.static(tuning.min_padded_remainder(pad)):
                                end = ti.min(s1 + pad - rem, start[ncells])
                        for j in range(s0, end):
                            if ti.static(not masked):
                                hook(si, src, j, acc)
                            elif ti.static(pad == 1):
                                hook(si, src, j, True, acc)
                            else:
                                hook(si, src, j, j < s1, acc)

    @ti.func
    def _ball_range(self, u, row, reach, x0, x1, n):
        """The cells [a0, a1] of row `row` (a0 > a1: none) that can hold a neighbour of the particle at u (cell
        units): a kept pair has r < reach * width (set_support; update_reach), so the row's gap g across the other
        axes, then the chord sqrt(R^2 - g^2) along axis 0, R = reach + 0.01 (above round-off); the outermost cells
        hold clamped particles: unbounded outward. The same pairs (docs/performance.md §2a, "A ball ...")."""
        r_big = ti.cast(reach, float) + 0.01
        g2 = 0.0
        for d in ti.static(range(1, self.dim)):
            k = row[d]
            below = ti.select(k > 0, ti.cast(k, float) - u[d], 0.0)          # u below the cell
            above = ti.select(k < n[d] - 1, u[d] - ti.cast(k + 1, float), 0.0)  # u above it
            g2 += ti.max(0.0, ti.max(below, above)) ** 2
        a0, a1 = 1, 0
        if g2 < r_big * r_big:
            e = ti.sqrt(r_big * r_big - g2)
            klo = ti.min(ti.max(ti.cast(ti.floor(u[0] - e), ti.i32), 0), n[0] - 1)
            khi = ti.min(ti.max(ti.cast(ti.floor(u[0] + e), ti.i32), 0), n[0] - 1)
            a0, a1 = ti.max(x0, klo), ti.min(x1, khi)
        return a0, a1


def max_cells_for(box, radius, factor=1.0, reach=None):
    """Cells needed for width `radius * factor / reach` over the padded box (for the allocation)."""
    reach = CellGrid.REACH if reach is None else reach
    ext = np.asarray(box.hi, float) - np.asarray(box.lo, float) + 2.0 * radius
    return int(np.prod(np.maximum(1, np.floor(ext / (radius * factor / reach)).astype(int))))


