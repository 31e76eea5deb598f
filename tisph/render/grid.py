"""SPH interpolation of a 2D particle field onto a pixel grid (the contour renderer's input).

For a pixel centre x_p the SPH estimate of a field q is the scatter sum (Monaghan 1992, ARA&A 30, 543, §2;
the same sum as sarracen's `interpolate_2d`, Harris & Tricco 2023)

    q(x_p) = sum_j (m_j / rho_j) q_j W(|x_p - x_j|, h_j),

each particle using its own smoothing length h_j. With `normalise=True` it is divided by the Shepard sum
S(x_p) = sum_j (m_j / rho_j) W(|x_p - x_j|, h_j), which restores a uniform field exactly where the kernel
sum is deficient: next to walls (no ghosts here) and at the edge of empty regions.

Unlike sarracen's per-particle scatter onto pixels (float atomics), this is a gather: the particles are
binned by `neighbours.CellGrid` (cells of half the largest support, counting sort), copied into cell order,
and every pixel sums over the rows of cells that its support's ball touches (`for_each_row`), LANES particles at
a time into separate partial sums added in a fixed order (`_row_hook`). Each pixel writes only itself: no
atomics, bitwise deterministic (docs/design.md §2.7, §3.3.8). No Python loop runs over particles or pixels.

Pixel (ix, iy) has its centre at box_lo + (i + 1/2) * (box_hi - box_lo) / res; images are (ny, nx) arrays
with row 0 at the lowest y (matplotlib's origin="lower").
"""
import numpy as np
import taichi as ti

from ..errors import TisphError
from ..physics.kernels import make_kernel
from ..backend import np_float
from ..core.box import Box
from ..core.neighbours import CellGrid

LANES = 4  # candidates a pixel sums at once, each into its own partial sum (see FieldInterpolator._row_hook)


@ti.data_oriented
class _ParticleSet:
    """What the pixel gather reads of each particle: x position, vol = m/rho, ih = 1/h (its inverse smoothing
    length: no division per pixel and particle), q fields."""

    def __init__(self, capacity, fields):
        self.x = ti.Vector.field(2, float)        # position
        self.vol = ti.field(float)                # m_j / rho_j, the particle's volume
        self.ih = ti.field(float)                 # 1 / smoothing length
        # the fields being rendered, one scalar field each (a 1-vector field made after the first kernel ran
        # fails Taichi 1.7.4's member-shape check)
        self.q = [ti.field(float) for _ in range(fields)]
        fb = ti.FieldsBuilder()
        # LANES more than `capacity`: a row's last block of lanes reads up to LANES - 1 past the set's end
        fb.dense(ti.i, capacity + LANES).place(self.x, self.vol, self.ih, *self.q)
        self._tree = fb.finalize()


@ti.data_oriented
class FieldInterpolator:
    """Renders particle fields onto a fixed (nx, ny) pixel grid over [box_lo, box_hi] (2D only).

    `n_max` is the initial particle capacity. A later call with more particles reallocates the particle
    fields and the cell grid (capacity at least doubles, so a growing N costs O(log N) reallocations, each
    recompiling the three small kernels once); fewer particles reuse the fields. `max_cells` caps the cell
    grid (default 2 * capacity + 4096); past the cap the cells get wider, which is slower but still exact.
    `fields` is how many fields one call may render at once (`interpolate_fields`): they share the particles'
    kernel weights, so two fields cost about one.
    """

    def __init__(self, box_lo, box_hi, res, kernel_name="gaussian", n_max=4096, *, max_cells=None, fields=1):
        self.box_lo = np.asarray(box_lo, float).reshape(2)
        self.box_hi = np.asarray(box_hi, float).reshape(2)
        if not np.all(self.box_hi > self.box_lo):
            raise TisphError(f"render box needs box_hi > box_lo, got {self.box_lo} .. {self.box_hi}")
        self.res = (int(res[0]), int(res[1]))
        nx, ny = self.res
        if nx < 1 or ny < 1:
            raise TisphError(f"render resolution must be positive, got {res}")
        self.kernel = make_kernel(kernel_name, 2)
        self.dx = (self.box_hi - self.box_lo) / np.array([nx, ny], float)   # pixel size per axis
        # Python floats of a data_oriented object are compile-time constants of its kernels
        self._lo0, self._lo1 = float(self.box_lo[0]), float(self.box_lo[1])
        self._dx0, self._dx1 = float(self.dx[0]), float(self.dx[1])
        self.fields = int(fields)
        if self.fields < 1:
            raise TisphError(f"an interpolator renders at least one field, got fields={fields}")
        self.image = [ti.field(float, shape=(ny, nx)) for _ in range(self.fields)]   # sum_j vol_j q_j W_pj
        self.shepard = ti.field(float, shape=(ny, nx))   # sum_j vol_j W_pj
        self._max_cells = max_cells
        self.capacity = 0
        self._raw = self._sorted = self._grid = None
        self._retired = []   # particle sets of smaller capacities (see _allocate)
        self._allocate(max(int(n_max), 1))

    # ------------------------------------------------------------------ storage
    def _allocate(self, capacity):
        if self._raw is not None:
            # kept, not destroyed: destroying a FieldsBuilder tree after other trees' kernels ran crashed
            # Taichi 1.7.4 (a segfault, tests/test_render.py); the capacity doubles, so the retired sets hold
            # at most as much as the live ones
            self._retired.extend([self._raw, self._sorted])
        self.capacity = capacity
        self._raw = _ParticleSet(capacity, self.fields)      # input order
        self._sorted = _ParticleSet(capacity, self.fields)   # cell order (what the pixel gather reads)
        cells = self._max_cells if self._max_cells is not None else 2 * capacity + 4096
        # CellGrid's own cell/order arrays are sized `capacity`; its int fields cannot be freed, but the
        # capacity doubles, so all grids together hold at most twice the final size.
        self._grid = CellGrid(Box.open(self.box_lo, self.box_hi), capacity, cells)

    def _columns(self, n, x, m, rho, h, qs):
        x = np.asarray(x, float)
        if x.ndim != 2 or x.shape[1] != 2:
            raise TisphError(f"positions must have shape (N, 2), got {x.shape}")
        cols = []
        named = [("m", m), ("rho", rho), ("h", h)] + [("q", q) for q in qs]
        for name, a in named:
            a = np.asarray(a, float)
            if a.ndim > 1 or (a.ndim == 1 and len(a) != n):
                raise TisphError(f"{name} must be a scalar or have shape ({n},), got {a.shape}")
            cols.append(np.broadcast_to(a, (n,)))
        m, rho, h = cols[:3]
        if not (np.all(rho > 0.0) and np.all(h > 0.0)):
            raise TisphError("rendering needs rho > 0 and h > 0 for every particle")
        return x, m / rho, h, cols[3:]

    def _load(self, n, x, vol, h, q):
        fp = np_float()
        cap = self.capacity + LANES  # the sets hold LANES more (see _ParticleSet)

        def pad(a, shape):
            out = np.zeros(shape, fp)
            out[:n] = a
            return out
        self._raw.x.from_numpy(pad(x, (cap, 2)))
        self._raw.vol.from_numpy(pad(vol, cap))
        self._raw.ih.from_numpy(pad(1.0 / h, cap))
        for field, col in zip(self._raw.q, q):   # fields beyond the given ones are not read back
            field.from_numpy(pad(col, cap))

    # ------------------------------------------------------------------ kernels
    @ti.kernel
    def _sort(self, raw: ti.template(), srt: ti.template(), order: ti.template(), n: ti.i32):
        """srt[k] <- raw[order[k]]: particles in cell order, so each row of cells is a contiguous range."""
        for k in range(n):
            j = order[k]
            srt.x[k] = raw.x[j]
            srt.vol[k] = raw.vol[j]
            srt.ih[k] = raw.ih[j]
            for f in ti.static(range(self.fields)):
                srt.q[f][k] = raw.q[f][j]

    @ti.func
    def _row_hook(self, xp: ti.template(), src: ti.template(), s0, s1, acc: ti.template()):
        """A row's particles' share of a pixel, LANES at a time: lane l of block b adds particle
        j = s0 + LANES b + l into its own partial sum acc[:, l] (vol_j W(|x_p - x_j|, h_j) * (q_j, 1), one entry
        per field); lanes past the row (j >= s1) add exactly 0. Separate sums need no reassociation, so LLVM can
        put the lanes in one vector also with fast-math off (IEEE arithmetic, as exact sums run). A main-job frame
        (n = 81, both fields, 320^2 pixels, two threads, fast-math off): 94 ms one candidate at a time with a
        division by h_j each, 69 ms with 1/h_j stored, 35 ms in 4 lanes (2: 48 ms, 8: 41 ms; 2026-12-24).
        W is exactly 0 beyond the particle's own support, so the candidates need no distance test."""
        for b in range((s1 - s0 + LANES - 1) // LANES):
            j0 = s0 + LANES * b
            for lane in ti.static(range(LANES)):
                j = j0 + lane
                d = xp - src.x[j]
                wv = ti.select(j < s1, src.vol[j] * self.kernel.w_ih(d.dot(d), src.ih[j]), 0.0)
                for f in ti.static(range(self.fields)):
                    acc[f, lane] += wv * src.q[f][j]
                acc[self.fields, lane] += wv

    @ti.kernel
    def _gather(self, grid: ti.template(), srt: ti.template()):
        for iy, ix in self.shepard:
            xp = ti.Vector([self._lo0 + (ix + 0.5) * self._dx0, self._lo1 + (iy + 0.5) * self._dx1])
            acc = ti.Matrix.zero(float, self.fields + 1, LANES)
            # the grid has no ghosts binned (gstart stays all zero), so passing `srt` twice adds no candidate
            grid.for_each_row(xp, srt, srt, self._row_hook, xp, acc)
            for f in ti.static(range(self.fields + 1)):  # the lanes' partial sums, in a fixed order
                total = acc[f, 0]
                for lane in ti.static(range(1, LANES)):
                    total += acc[f, lane]
                if ti.static(f < self.fields):
                    self.image[f][iy, ix] = total
                else:
                    self.shepard[iy, ix] = total

    # ------------------------------------------------------------------ public
    def interpolate(self, x, m, rho, h, q, normalise=False, *, empty=0.0):
        """The field q of N particles on the pixel grid, as a float64 array of shape (ny, nx).

        x: (N, 2) positions; m, rho, h, q: (N,) arrays or scalars. normalise=True divides by the Shepard
        sum; pixels that no particle reaches (Shepard sum exactly 0) then get `empty`. N may change from
        call to call (see the class docstring)."""
        return self.interpolate_fields(x, m, rho, h, [q], normalise, empty=empty)[0]

    def interpolate_fields(self, x, m, rho, h, qs, normalise=False, *, empty=0.0):
        """Several fields of the same particles (at most `fields`) in one gather: a list of (ny, nx) arrays,
        each what `interpolate` gives for that q."""
        qs = list(qs)
        if not 1 <= len(qs) <= self.fields:
            raise TisphError(f"this interpolator renders 1 to {self.fields} fields at once, got {len(qs)}")
        x = np.asarray(x, float)
        n = int(x.shape[0]) if x.ndim == 2 else -1
        x, vol, h, q = self._columns(n, x, m, rho, h, qs)
        nx, ny = self.res
        if n == 0:
            return [np.full((ny, nx), empty if normalise else 0.0) for _ in qs]
        if n > self.capacity:
            self._allocate(max(n, 2 * self.capacity))
        self._load(n, x, vol, h, q)
        grid = self._grid
        grid.set_support(self.kernel.support * float(np.max(h)))
        grid._bin(self._raw.x, n, grid.cell, grid.count, grid.start, grid.order)
        self._sort(self._raw, self._sorted, grid.order, n)
        self._gather(grid, self._sorted)
        imgs = [self.image[f].to_numpy().astype(np.float64) for f in range(len(qs))]
        if not normalise:
            return imgs
        shep = self.shepard.to_numpy().astype(np.float64)
        return [np.divide(img, shep, out=np.full_like(img, float(empty)), where=shep > 0.0) for img in imgs]

    def pixel_centres(self):
        """(X, Y), each (ny, nx): the coordinates at which `interpolate` evaluates the field."""
        nx, ny = self.res
        xs = self.box_lo[0] + (np.arange(nx) + 0.5) * self.dx[0]
        ys = self.box_lo[1] + (np.arange(ny) + 0.5) * self.dx[1]
        return np.meshgrid(xs, ys, indexing="xy")
