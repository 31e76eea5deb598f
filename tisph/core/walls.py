"""Reflecting walls by mirror ghost particles (physics.md §8), for boxes in 1D, 2D and 3D.

For each real particle within its reach of a wall ("Which ghosts", below), a ghost sits at the mirrored
position with the normal velocity reversed and the tangential kept (free slip), and the same m, rho, p, h.
Edges and corners mirror across every wall involved: each ghost has a per-axis code 0 (none), 1 (lower wall),
2 (upper wall), and the 3^dim - 1 codes are compile-time combinations. Ghosts never move on their own; they
are rebuilt from the reals every step. For a real-ghost pair the acoustic u* is 0 (equal p and Z, opposite
normal velocity): the wall reflects.

Crossing. Ghosts alone do not keep every particle inside: the repulsion between a particle and its own image
vanishes as the two meet at the wall (grad W(0) = 0 for every kernel here), and in the implosion the first
layer at the diaphragm-wall junction reaches the wall within ~40 steps at any resolution. In the mirrored
system (e.g. the full implosion box, where the wall is a symmetry line) that is two particles passing each
other, which SPH allows. `reflect_i` (called in the drift) continues exactly that symmetry: a particle that crossed a wall during the
drift is replaced by its image (position mirrored, normal velocity components reversed), so a walled box
evolves exactly as the corresponding quadrant of the mirrored system. Crossings are counted and reported in
diagnostics.csv; a particle still outside after the reflection is a failure (physics.md §10).

Which ghosts. A ghost of i across a wall at distance d_i pairs with a real j (distance d_j) only if
d_i + d_j <= |x_j - ghost| < s (h_i + h_j) / 2 (s the support in units of h), i.e. (d_i - s h_i / 2) +
(d_j - s h_j / 2) < 0: one of the two is nearer the wall than half its own support. With H the largest h of the
reals that are (per wall side), i needs the ghost only if d_i < s (h_i + H) / 2 (if j is one of them, h_j <= H; if
i is, d_i < s h_i / 2 already); an edge or corner image needs it for each of its walls. That bound is at most the
largest support s h_max, the radius every particle used before: with constant h the two are the same, with
adaptive h they differ where h varies, e.g. Sedov's hot core, whose h (4x the wall's) made 1.3 ghosts a real.
Only ghosts without a single real within reach are left out, so every sum keeps its terms; the
vectorised rows may group them differently (Sod, 153 particles, to t = 0.2: 1e-14 relative; the implosion,
constant h: the same bits); Sedov at 104² to t = 0.1 kept 13 068 ghosts for 10 816 reals, now 1 728, and runs in
half the time (benchmarks/NOTES.md, twenty-eighth session).
"""
import itertools

import numpy as np
import taichi as ti


@ti.data_oriented
class MirrorWalls:
    def __init__(self, box, support, serial=False, copy_u=False):
        """`support`: the kernel's support in units of h, for each particle's reach ("Which ghosts", above);
        `serial`: the ghost-copy loops run serially (small N on the CPU, core/loops.py); `copy_u`: ghosts also get
        their sources' u (for the energy-weighted density, physics/density.py)."""
        dim = box.dim
        self.serial = serial
        self.copy_u = bool(copy_u)
        # the passes keep a pair a hair (1e-6) beyond the support (passes.may_interact): the rule is wider still
        self.support = float(support) * (1.0 + 1e-5)
        self.dim, self.lo, self.hi, self.walls = dim, list(box.lo), list(box.hi), box.walls
        self.codes = [code for code in itertools.product((0, 1, 2), repeat=dim)
                      if any(code) and all(self.walls[d] or code[d] == 0 for d in range(dim))]

    def count_np(self, x, h, radius):
        """How many ghosts `generate` makes for the positions x (N x dim) and smoothing lengths h at `radius`,
        in NumPy (the same rule: a particle gets the image of a code if it is nearer than `radius`, and than its
        reach across that wall ("Which ghosts"), to each of the code's walls): sizes the first ghost set before
        any kernel is compiled for it (simulation.py)."""
        x = np.asarray(x, float).reshape(-1, self.dim)
        h = np.asarray(h, float).reshape(-1)
        dist = {}
        for d in range(self.dim):
            for c, gap in ((1, x[:, d] - self.lo[d]), (2, self.hi[d] - x[:, d])):
                near_own = gap < 0.5 * self.support * h
                big = h[near_own].max() if near_own.any() else 0.0
                dist[d, c] = gap < np.minimum(radius, 0.5 * self.support * (h + big))
        total = 0
        for code in self.codes:
            near = np.ones(len(x), bool)
            for d, c in enumerate(code):
                if c:
                    near &= dist[d, c]
            total += int(np.count_nonzero(near))
        return total

    @ti.func
    def mirror(self, x, flip):
        """Mirror position x across the walls named by the per-axis codes `flip`."""
        y = x
        for d in ti.static(range(self.dim)):
            if flip[d] == 1:
                y[d] = 2.0 * self.lo[d] - x[d]
            elif flip[d] == 2:
                y[d] = 2.0 * self.hi[d] - x[d]
        return y

    @ti.func
    def reflect_velocity(self, v, flip):
        w = v
        for d in ti.static(range(self.dim)):
            if flip[d] != 0:
                w[d] = -v[d]
        return w

    @ti.func
    def reflect_i(self, r: ti.template(), i):
        """Mirror particle i back inside if it crossed a wall, with the normal components of its velocities
        (half-kicked and predicted) reversed; returns 1 if it crossed, else 0."""
        flip = ti.Vector.zero(ti.i32, self.dim)
        crossed = 0
        for d in ti.static(range(self.dim)):
            if ti.static(self.walls[d]):
                if r.x[i][d] < self.lo[d]:
                    flip[d] = 1
                    crossed = 1
                elif r.x[i][d] > self.hi[d]:
                    flip[d] = 2
                    crossed = 1
        if crossed:
            r.x[i] = self.mirror(r.x[i], flip)
            r.v[i] = self.reflect_velocity(r.v[i], flip)
            r.v_half[i] = self.reflect_velocity(r.v_half[i], flip)
        return crossed

    @ti.kernel
    def generate(self, reals: ti.template(), ghosts: ti.template(), radius: float) -> ti.i32:
        """Write the ghosts of all reals within `radius` of a wall; returns how many there are (they are
        stored only up to the capacity; a larger count means: grow and call again). Serial, so the ghost
        order is deterministic."""
        return self.generate_loops(reals, ghosts, radius)

    @ti.func
    def generate_loops(self, reals: ti.template(), ghosts: ti.template(), radius):
        ghosts.count[None] = 0
        ti.loop_config(serialize=True)
        for _ in range(1):  # one serial task: the side maxima below are loop-carried locals
            # big_lo/hi[d]: the largest h of the reals nearer to that wall than half their support ("Which ghosts")
            big_lo = ti.Vector.zero(float, self.dim)
            big_hi = ti.Vector.zero(float, self.dim)
            for i in range(reals.n):
                half = 0.5 * self.support * reals.h[i]
                for d in ti.static(range(self.dim)):
                    if ti.static(self.walls[d]):
                        if reals.x[i][d] - self.lo[d] < half:
                            big_lo[d] = ti.max(big_lo[d], reals.h[i])
                        if self.hi[d] - reals.x[i][d] < half:
                            big_hi[d] = ti.max(big_hi[d], reals.h[i])
            for i in range(reals.n):
                self._images_of(reals, ghosts, radius, big_lo, big_hi, i)
        return ghosts.count[None]

    @ti.func
    def _images_of(self, reals: ti.template(), ghosts: ti.template(), radius, big_lo, big_hi, i):
        """Append particle i's images (every code whose walls are all within i's reach) to the ghosts."""
        xi = reals.x[i]
        for code in ti.static(self.codes):
            near = True
            for d in ti.static(range(self.dim)):
                if ti.static(code[d] != 0):
                    gap, big = 0.0, 0.0
                    if ti.static(code[d] == 1):
                        gap, big = xi[d] - self.lo[d], big_lo[d]
                    else:
                        gap, big = self.hi[d] - xi[d], big_hi[d]
                    # never past `radius`, the grid's padding for ghosts (simulation._support_and_width)
                    if gap >= ti.min(radius, 0.5 * self.support * (reals.h[i] + big)):
                        near = False
            if near:
                k = ghosts.count[None]
                ghosts.count[None] = k + 1
                if k < ghosts.capacity:
                    flip = ti.Vector(code, dt=ti.i32)
                    ghosts.src[k] = i
                    ghosts.flip[k] = flip
                    ghosts.x[k] = self.mirror(xi, flip)

    @ti.kernel
    def fill_geometry(self, reals: ti.template(), ghosts: ti.template(), n: ti.i32):
        """What the density pass reads of a ghost: position, mass, smoothing length (and u, `copy_u`)."""
        self.fill_geometry_loops(reals, ghosts, n)

    @ti.func
    def fill_geometry_loops(self, reals: ti.template(), ghosts: ti.template(), n):
        ti.loop_config(serialize=self.serial)
        for k in range(n):
            i = ghosts.src[k]
            ghosts.x[k] = self.mirror(reals.x[i], ghosts.flip[k])
            ghosts.m[k] = reals.m[i]
            ghosts.h[k] = reals.h[i]
            if ti.static(self.copy_u):
                ghosts.u[k] = reals.u[i]

    @ti.kernel
    def fill_gradients(self, reals: ti.template(), ghosts: ti.template(), n: ti.i32):
        """The gradient pass's fields of a ghost (core/gradients.py), mirrored: with R = diag(+-1) the
        reflection, p_g(y) = p(R y) gives grad p_g = R grad p, and v_g(y) = R v(R y) gives
        grad v_g = R (grad v) R."""
        self.fill_gradients_loops(reals, ghosts, n)

    @ti.func
    def fill_gradients_loops(self, reals: ti.template(), ghosts: ti.template(), n):
        ti.loop_config(serialize=self.serial)
        for k in range(n):
            i = ghosts.src[k]
            s = ti.Vector([ti.select(ghosts.flip[k][d] != 0, -1.0, 1.0) for d in ti.static(range(self.dim))])
            ghosts.grad_p[k] = s * reals.grad_p[i]
            ghosts.grad_rho[k] = s * reals.grad_rho[i]
            ghosts.grad_v[k] = reals.grad_v[i] * s.outer_product(s)
            ghosts.inv_spacing[k] = reals.inv_spacing[i]
            if ti.static(hasattr(ghosts, "renorm")):
                ghosts.renorm[k] = reals.renorm[i] * s.outer_product(s)

    @ti.kernel
    def fill_state(self, reals: ti.template(), ghosts: ti.template(), n: ti.i32):
        """What the force pass reads of a ghost: the source's velocity (normal reversed), rho, p, c, h."""
        self.fill_state_loops(reals, ghosts, n)

    @ti.func
    def fill_state_loops(self, reals: ti.template(), ghosts: ti.template(), n):
        ti.loop_config(serialize=self.serial)
        for k in range(n):
            i = ghosts.src[k]
            ghosts.v[k] = self.reflect_velocity(reals.v[i], ghosts.flip[k])
            ghosts.rho[k] = reals.rho[i]
            ghosts.p[k] = reals.p[i]
            ghosts.c[k] = reals.c[i]
            ghosts.h[k] = reals.h[i]
