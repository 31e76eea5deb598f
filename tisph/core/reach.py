"""The per-cell search reach of adaptive h (CellGrid's `variable_reach`; docs/performance.md §2a).

With adaptive h the cells are sized for the smallest support and every cell searches its own number of cells,
an exact bound from the supports of the particles around it, so the candidates follow the local h instead of
the largest h anywhere. A mixin of core.neighbours.CellGrid, which allocates its fields (cell_k, reach_of,
the dilation's stages) and calls `update_reach` after binning.
"""
import taichi as ti


class VariableReach:
    def update_reach(self, reals, ghosts, n_ghosts, support):
        """After binning (reals sorted, ghosts binned, their h filled): each cell's search reach, an exact bound
        for the pairs of the passes. A pair interacts only if r < support * (h_i + h_j)/2, and two particles
        whose cells are d cells apart along an axis are more than (d - 1) widths apart, so j must be found
        from i's cell c if d <= ceil(support (h_i + h_j) / (2 width)) <= ceil((k(c) + k(c')) / 2), with own
        reach k(c) = ceil(support * max h in c / width). Let D(c) = max of k(c') over the cells c' that have c
        within k(c') cells (an exact max-dilation: each cell spreads its own k as far as k, axis by axis, the
        value being its own radius). Then reach(c) = ceil((k(c) + D(c)) / 2) covers every pair: a c' with
        k(c') <= k(c) needs at most k(c) <= reach(c); one with k(c') > k(c) needs at most k(c') cells, so c is
        within k(c') of c', D(c) >= k(c'), and the need ceil((k(c) + k(c'))/2) <= reach(c). So a dense particle
        next to dense ones searches few cells, one next to a large-h particle about half way to that one's
        reach (docs/performance.md §2a). Integer work only, so runs stay bitwise deterministic; the candidate
        set may be larger than the neighbours, never smaller. Serial (small N, core/loops.py): one launch."""
        if self.serial:
            self._reach_serial(reals, ghosts, n_ghosts, float(support))
            return
        self._own_reach(reals, ghosts, n_ghosts, float(support))
        self._dilate()

    @ti.kernel
    def _reach_serial(self, reals: ti.template(), ghosts: ti.template(), n_ghosts: ti.i32, support: float):
        self.reach_serial_loops(reals, ghosts, n_ghosts, support)

    @ti.func
    def reach_serial_loops(self, reals: ti.template(), ghosts: ti.template(), n_ghosts, support):
        """update_reach in serial loops (one launch, or part of a fused step: core/fused_step.py)."""
        self._own_reach_loop(reals, ghosts, n_ghosts, support)
        self._dilate_loops()

    @ti.kernel
    def _own_reach(self, reals: ti.template(), ghosts: ti.template(), n_ghosts: ti.i32, support: float):
        self._own_reach_loop(reals, ghosts, n_ghosts, support)

    @ti.func
    def _own_reach_loop(self, reals: ti.template(), ghosts: ti.template(), n_ghosts: ti.i32, support: float):
        ncells = self._ncells()
        scale = support * self.inv_width[None] * (1.0 + 1e-9)  # a hair up: ceil never rounds a reach down
        ti.loop_config(serialize=self.serial)
        for c in range(ncells):
            hm = 0.0
            for j in range(self.start[c], self.start[c + 1]):
                hm = ti.max(hm, reals.h[j])
            for j in range(self.gstart[c], self.gstart[c + 1]):
                hm = ti.max(hm, ghosts.h[j])
            self.cell_k[c] = ti.cast(ti.ceil(hm * scale), ti.i32)

    @ti.kernel
    def _dilate(self):
        self._dilate_loops()

    @ti.func
    def _dilate_loops(self):
        """reach_of = ceil((k + D) / 2), D the exact max-dilation of k with each cell's own k as its radius
        (update_reach). Per axis, each non-zero cell spreads its value as far as the value (an integer atomic
        max: the result does not depend on the order); after axis a a cell holds the largest k whose source
        lies within k of it along the axes done so far, so the last axis gives D, exactly. Only non-zero cells
        spread (Sod 1000: 45 -> 12 µs a step against every cell gathering)."""
        ncells = self._ncells()
        for a in ti.static(range(self.dim)):
            fr = ti.static(self._stages[0 if a == 0 else 1 + (a - 1) % 2])
            to = ti.static(self._stages[1 + a % 2])
            ti.loop_config(serialize=self.serial)
            for c in range(ncells):
                to[c] = 0
            ti.loop_config(serialize=self.serial)
            for c in range(ncells):
                m = fr[c]
                if m > 0:
                    cc = self.unflat(c)
                    for d in range(ti.max(cc[a] - m, 0), ti.min(cc[a] + m, self.ncell[None][a] - 1) + 1):
                        e = cc
                        e[a] = d
                        ti.atomic_max(to[self.flat(e)], m)
        dil = ti.static(self._tmp[(self.dim - 1) % 2])
        ti.loop_config(serialize=self.serial)
        for c in range(ncells):
            k = self.cell_k[c]
            self.reach_of[c] = (k + ti.max(dil[c], k) + 1) // 2
