"""The collected walk of the pair passes (CellGrid's `for_each_pair`; docs/performance.md §2g) and its replay
from the step's pair list (core/pair_list.py). A mixin of core.neighbours.CellGrid, whose rows it walks
(`_row_cells`, the cell ranges `start` and `gstart`).
"""
import taichi as ti

from . import tuning


class PairWalk:
    PAIR_BUFFER = 64  # candidates kept per set before for_each_pair runs its hook over them (any count is exact)
    # variable reach (adaptive h): the rows cached by a walking pass are those of a reach up to this many cells
    # per dimension (Noh 100^2 has reaches 2-6, the 2D Sedov blast 4-10); a cell of larger reach walks uncached
    CACHED_REACH = {1: 0, 2: 8, 3: 4}

    def _cached_rows(self):
        """How many rows' cells a walking pass computes up front (all of them at constant reach)."""
        reach = self.CACHED_REACH[self.dim] if self.variable_reach else self.reach
        return (2 * reach + 1) ** (self.dim - 1)

    @ti.func
    def for_each_pair(self, xi, reals: ti.template(), ghosts: ti.template(), near: ti.template(),
                      hook: ti.template(), si: ti.template(), acc: ti.template(), pad: ti.template()):
        """hook(si, src, j, True, acc) for every candidate j of for_each_neighbour with near(si, src, j) True, in
        two phases per set: the cheap test `near` walks the rows and keeps the indices that pass in a local buffer
        of PAIR_BUFFER; when it is full, or the rows are done, the hook runs over the buffer, a loop of pairs
        only. A costly hook thus runs on the pairs inside the support (about half of the candidates in 2D, docs/
        performance.md §2g) in one long loop, where the branch-free row loop runs it on every candidate in rows
        of ~18. Nothing is capped: a full buffer is emptied and the walk goes on where it stopped. `pad` > 1
        rounds each run of the hook up to a multiple of `pad` (tuning.collected_pad, min_padded_remainder) with
        lanes hook(si, src, j, False, acc) that must add exact zeros (the for_each_candidate hooks place them far
        away): LLVM's vector loop then takes the run whole instead of leaving its remainder to the scalar loop
        (docs/performance.md §2k)."""
        self.for_each_listed_pair(0, xi, reals, ghosts, near, hook, si, acc, None, "", pad)

    @ti.func
    def for_each_listed_pair(self, i, xi, reals: ti.template(), ghosts: ti.template(), near: ti.template(),
                             hook: ti.template(), si: ti.template(), acc: ti.template(), pairs: ti.template(),
                             role: ti.template(), pad: ti.template()):
        """for_each_pair for real particle i with a core.pair_list.PairList `pairs` (None: none): role "record"
        also stores the kept indices in i's slots, role "replay" takes them from there instead of walking the
        rows (where the list is valid: otherwise it walks). The same pairs in the same order either way."""
        c = self.cell_coords(xi)
        if ti.static(self.variable_reach):
            self._pairs(i, xi, c, self.reach_of[self.flat(c)], reals, ghosts, near, hook, si, acc, pairs, role, pad)
        else:
            self._pairs(i, xi, c, ti.static(self.reach), reals, ghosts, near, hook, si, acc, pairs, role, pad)

    @ti.func
    def _pairs(self, i, xi, c, reach, reals: ti.template(), ghosts: ti.template(), near: ti.template(),
               hook: ti.template(), si: ti.template(), acc: ti.template(), pairs: ti.template(), role: ti.template(),
               pad: ti.template()):
        n = self.ncell[None]
        x0 = ti.max(c[0] - reach, 0)
        x1 = ti.min(c[0] + reach, n[0] - 1)
        u = (xi - self.lo[None]) * self.inv_width[None]
        rows = 1
        for _ in ti.static(range(self.dim - 1)):
            rows *= 2 * reach + 1
        record = ti.static(role == "record")
        replay = ti.static(role == "replay")
        listed = ti.static(record or replay)
        ok = False  # the list holds (replay) or takes (record) this step's pairs
        pos = 0     # the next slot of i in the list: the kept reals, then the kept ghosts
        if ti.static(listed):
            ok = pairs.valid[None] != 0
            pos = pairs.off[i]
        # The walking passes (record, or no list) compute every row's cells once, up front (with adaptive h up to
        # CACHED_REACH): the rows' set-ups (a square root each, _ball_range) are then independent and overlap, and
        # both sets walk the same cells; the walk takes a row's candidates in counted runs. A replaying pass keeps
        # the walk of one candidate at a time for its fallback (an invalid list): with the counted runs in the
        # same kernel, LLVM compiled riemann-muscl's replayed force hook ~7 % slower (docs/performance.md §2j).
        counted = ti.static(not replay)
        cap = ti.static(self._cached_rows() if counted else 1)
        rc0 = ti.Vector.zero(ti.i32, cap)  # row q's cells: [rc0[q], rc1[q])
        rc1 = ti.Vector.zero(ti.i32, cap)
        cached = False  # variable reach: a cell whose reach has more rows than the cache walks them uncached
        if ti.static(counted):
            cached = rows <= cap
            if cached:
                for q in range(rows):
                    rc0[q], rc1[q] = self._row_cells(u, c, reach, x0, x1, q)
        for s, src, start in ti.static(((0, reals, self.start), (1, ghosts, self.gstart))):
            buf = ti.Vector.zero(ti.i32, ti.static(self.PAIR_BUFFER + max(pad, 1) - 1))
            r, j, e = 0, 0, 0  # the walk's cursor: next row r, candidates j ... e - 1 of the current row
            left = 0  # replay: indices of this set still to take from the list
            if ti.static(replay):
                if ok:
                    left = pairs.kept[i][s]
            taken = 0  # record: indices of this set stored
            walk = True  # replay from a valid list: no walk
            if ti.static(replay):
                walk = not ok
            more = walk | (left > 0)  # a walk always starts (row 0); a replay while indices are left
            while more:
                k = 0
                if ti.static(replay):
                    if ok:
                        k = ti.min(left, ti.static(self.PAIR_BUFFER))
                        for m in range(k):
                            buf[m] = pairs.idx[pos + m]
                        pos += k
                        left -= k
                if walk:
                    while (k < ti.static(self.PAIR_BUFFER)) & ((j < e) | (r < rows)):
                        # the keep is branch-free: the test's outcome is random in a disordered set
                        if j < e:
                            if ti.static(counted):  # a run that cannot overflow the buffer
                                run = ti.min(e - j, ti.static(self.PAIR_BUFFER) - k)
                                for q in range(j, j + run):
                                    buf[k] = q
                                    k += ti.select(near(si, src, q), 1, 0)
                                j += run
                            else:
                                buf[k] = j
                                k += ti.select(near(si, src, j), 1, 0)
                                j += 1
                        else:
                            c0, c1 = 0, 0
                            if cached:
                                c0, c1 = rc0[r], rc1[r]
                            else:
                                c0, c1 = self._row_cells(u, c, reach, x0, x1, r)
                            j, e = start[c0], start[c1]
                            r += 1
                    if ti.static(record):
                        if ok:
                            for m in range(k):
                                pairs.idx[pos + m] = buf[m]
                            pos += k
                            taken += k
                # k kept pairs, then up to a whole vector block of padding lanes (valid False); the rule of the
                # candidate rows (neighbours.py `_rows`), written out here: through a shared ti.func returning the
                # padded count, riemann's force pass at n = 315 compiled 25 % slower (30 -> 38 ms)
                kk = k
                if ti.static(pad > 1):
                    rem = k & (pad - 1)
                    if rem >= ti.static(tuning.min_padded_remainder(pad)):
                        kk = k + pad - rem
                        for m in range(k, kk):
                            buf[m] = buf[0]  # any kept index: its lane is placed far away and adds exact zeros
                for m in range(kk):
                    hook(si, src, buf[m], m < k, acc)
                more = ti.select(walk, (j < e) | (r < rows), left > 0)
            if ti.static(record):
                if ok:
                    pairs.kept[i][s] = taken
