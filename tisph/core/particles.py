"""Particle storage in Taichi fields, sized to the scene (no padding to 3D, no unused fields).

Symbols (docs/design.md rule 7): x position [m], v velocity [m/s], m mass [kg], rho density [kg/m^dim], u specific
internal energy [J/kg] (PySPH uses u for x-velocity; here it is energy), p pressure, c sound speed, h
smoothing length. Pair code uses x_ij = x_i - x_j. Vectors are `ti.Vector.field(dim, float)` even for dim 1.

Two sets share one layout for what the pair loops read (x, v, m, rho, p, c, h), so a pair hook works on either:
  RealParticles  the evolved particles, kept in cell order (reordered every step by neighbours.CellGrid)
  GhostParticles the wall mirror images (walls.py), rebuilt every step from the real ones
"""
import numpy as np
import taichi as ti

from ..backend import np_float


def _vec(dim):
    return ti.Vector.field(dim, float)


@ti.data_oriented
class RealParticles:
    """The evolved particles. `permuted` lists the fields that carry state across steps; they are gathered
    into cell order every step with one generic kernel (no hand-kept copy list per field)."""
    is_ghost = False

    def __init__(self, dim, n, extra=None, serial=False, carried=False):
        """`extra`: name -> Taichi type of the method's pair fields (methods/base.py `pair_fields`); `serial`:
        the gather runs serially (small N on the CPU, core/loops.py); `carried`: the pair fields carry state
        from one step to the next (lagged gradients, core/gradients.py), so they are permuted with the rest."""
        self.dim, self.n = dim, n
        self.serial = serial
        self.x = _vec(dim)        # position
        self.v = _vec(dim)        # velocity at the force evaluation (predicted, physics.md §9 scheme)
        self.u = ti.field(float)  # specific internal energy at the force evaluation
        self.m = ti.field(float)  # mass
        self.h = ti.field(float)  # smoothing length
        self.a = _vec(dim)        # dv/dt from the last force pass
        self.du = ti.field(float)     # du/dt from the last force pass
        self.w = ti.field(float)      # a.v at the velocity of the last force pass (integrate.py, energy-exact kicks)
        self.v_half = _vec(dim)   # half-kicked velocity between kick-drift and kick
        self.u_half = ti.field(float)  # half-kicked energy
        self.ident = ti.field(ti.i32)  # the particle's index in the scene's initial state
        self.rho = ti.field(float)    # summation density, eq. (1)
        self.p = ti.field(float)      # pressure, eq. (19)
        self.c = ti.field(float)      # sound speed
        self.vsig = ti.field(float)   # max_j signal velocity v_sig,ij (physics.md §9)
        self.permuted = [self.x, self.v, self.u, self.m, self.h, self.a, self.du, self.w, self.v_half, self.u_half,
                         self.ident]
        # one array per field (SoA): a single dense node would interleave all fields into one ~250-byte record
        # per particle, and the vectorised pair loop would then gather every neighbour load (measured 1.35-1.7x
        # slower force pass, benchmarks/NOTES.md)
        self.extra = _extra_fields(self, extra)
        self.carried = list(self.extra) if carried else []
        self.permuted += self.carried
        self.scratch = [field_like(f, ti.i32 if f is self.ident else float) for f in self.permuted]
        fb = ti.FieldsBuilder()
        for f in (*self.permuted, self.rho, self.p, self.c, self.vsig, *self.scratch,
                  *(f for f in self.extra if not carried)):
            fb.dense(ti.i, n).place(f)
        self._tree = fb.finalize()

    @ti.kernel
    def gather(self, order: ti.template()):
        """Apply the permutation: field[k] <- field[order[k]] for every permuted field (via scratch)."""
        self.gather_loops(order)

    @ti.func
    def gather_loops(self, order: ti.template()):
        ti.loop_config(serialize=self.serial)
        for k in range(self.n):
            src = order[k]
            for f in ti.static(range(len(self.permuted))):
                self.scratch[f][k] = self.permuted[f][src]
        ti.loop_config(serialize=self.serial)
        for k in range(self.n):
            for f in ti.static(range(len(self.permuted))):
                self.permuted[f][k] = self.scratch[f][k]

    # the fields state() and snapshots read, in one kernel launch: a field's own to_numpy / from_numpy compiles
    # one kernel per field and Simulation (29 compilations a Simulation before, benchmarks/NOTES.md)
    STATE = ("x", "v", "m", "u", "h", "a", "du", "w", "ident", "rho", "p", "c", "vsig")

    def load(self, *, x, v, m, u, h, ident=None, a=None, du=None, w=None, rho=None):
        """Set the evolved fields (a, du, w and rho default to 0, ident to the scene order 0..n-1)."""
        n, dim, f = self.n, self.dim, np_float()
        vec = lambda q: np.ascontiguousarray(np.asarray(q, f).reshape(n, dim))  # noqa: E731
        sca = lambda q: np.ascontiguousarray(np.asarray(q, f).reshape(n))  # noqa: E731
        self._load(vec(x), vec(v), sca(m), sca(u), sca(h),
                   np.arange(n, dtype=np.int32) if ident is None else np.ascontiguousarray(ident, np.int32),
                   vec(np.zeros((n, dim)) if a is None else a), sca(np.zeros(n) if du is None else du),
                   sca(np.zeros(n) if w is None else w), sca(np.zeros(n) if rho is None else rho))

    @ti.kernel
    def _load(self, x: ti.types.ndarray(), v: ti.types.ndarray(), m: ti.types.ndarray(), u: ti.types.ndarray(),
              h: ti.types.ndarray(), ident: ti.types.ndarray(), a: ti.types.ndarray(), du: ti.types.ndarray(),
              w: ti.types.ndarray(), rho: ti.types.ndarray()):
        for i in range(self.n):
            for d in ti.static(range(self.dim)):
                self.x[i][d], self.v[i][d], self.a[i][d] = x[i, d], v[i, d], a[i, d]
            self.m[i], self.u[i], self.h[i], self.ident[i] = m[i], u[i], h[i], ident[i]
            self.du[i], self.w[i], self.rho[i] = du[i], w[i], rho[i]

    def to_numpy(self, names=("x", "v", "m", "u", "h", "rho", "p", "c", "a", "du", "ident")):
        """Copies of the named fields (any of STATE), in the current (cell) memory order."""
        unknown = set(names) - set(self.STATE)
        if unknown:
            raise KeyError(f"not a particle state field: {', '.join(sorted(unknown))}")
        n, dim, f = self.n, self.dim, np_float()
        out = {k: np.empty((n, dim) if isinstance(getattr(self, k), ti.MatrixField) else n,
                           np.int32 if k == "ident" else f) for k in self.STATE}
        self._dump(*(out[k] for k in self.STATE))
        return {k: out[k] for k in names}

    @ti.kernel
    def _dump(self, x: ti.types.ndarray(), v: ti.types.ndarray(), m: ti.types.ndarray(), u: ti.types.ndarray(),
              h: ti.types.ndarray(), a: ti.types.ndarray(), du: ti.types.ndarray(), w: ti.types.ndarray(),
              ident: ti.types.ndarray(), rho: ti.types.ndarray(), p: ti.types.ndarray(), c: ti.types.ndarray(),
              vsig: ti.types.ndarray()):
        for i in range(self.n):
            for d in ti.static(range(self.dim)):
                x[i, d], v[i, d], a[i, d] = self.x[i][d], self.v[i][d], self.a[i][d]
            m[i], u[i], h[i], du[i], w[i] = self.m[i], self.u[i], self.h[i], self.du[i], self.w[i]
            ident[i], rho[i], p[i], c[i], vsig[i] = self.ident[i], self.rho[i], self.p[i], self.c[i], self.vsig[i]


@ti.data_oriented
class GhostParticles:
    """Mirror images of real particles near walls (physics.md §8). `src` is the real particle (current memory
    index) and `flip` the per-axis mirror code: 0 none, 1 across the lower wall, 2 across the upper wall."""
    is_ghost = True

    def __init__(self, dim, capacity, extra=None):
        self.dim, self.capacity = dim, capacity
        self.x = _vec(dim)
        self.v = _vec(dim)
        self.m = ti.field(float)
        self.u = ti.field(float)  # the source's u: read only by the energy-weighted density (physics/density.py)
        self.rho = ti.field(float)
        self.p = ti.field(float)
        self.c = ti.field(float)
        self.h = ti.field(float)
        self.src = ti.field(ti.i32)
        self.flip = ti.Vector.field(dim, ti.i32)
        self.src_tmp = ti.field(ti.i32)
        self.flip_tmp = ti.Vector.field(dim, ti.i32)
        self.cell = ti.field(ti.i32)    # cell of each ghost (binning)
        self.order = ti.field(ti.i32)   # binning permutation
        self.count = ti.field(ti.i32, shape=())   # ghosts in use this step (may exceed capacity: grow)
        self.extra = _extra_fields(self, extra)
        fb = ti.FieldsBuilder()  # one array per field, as for the reals
        for f in (self.x, self.v, self.m, self.u, self.rho, self.p, self.c, self.h, self.src, self.flip, self.src_tmp,
                  self.flip_tmp, self.cell, self.order, *self.extra):
            fb.dense(ti.i, capacity).place(f)
        self._tree = fb.finalize()



def field_like(f, dtype=float, shape=None):
    """A new field of f's kind (scalar, or vector or matrix of f's sizes) holding `dtype`; unplaced unless
    `shape` is given (an unplaced field has no dtype yet, so the caller names it)."""
    if isinstance(f, ti.MatrixField):
        if f.ndim == 2:
            return ti.Matrix.field(f.n, f.m, dtype, shape=shape)
        return ti.Vector.field(f.n, dtype, shape=shape)
    return ti.field(dtype, shape=shape)


def _extra_fields(owner, extra):
    """Allocate (unplaced) fields named by `extra` (name -> scalar, vector or matrix type) as attributes of
    `owner`; returns them in order, for placement. Not state: recomputed every step from the state."""
    fields, owner.pair = [], {}
    for name, typ in (extra or {}).items():
        if hasattr(typ, "n") and hasattr(typ, "m") and typ.ndim == 2:
            f = ti.Matrix.field(typ.n, typ.m, float)
        elif hasattr(typ, "n"):
            f = ti.Vector.field(typ.n, float)
        else:
            f = ti.field(typ)
        setattr(owner, name, f)
        owner.pair[name] = f  # the pair loop reads them by name through this map
        fields.append(f)
    return fields
