"""The gradient pass of second-order methods: linearly exact (renormalised) gradients of v, p and rho
(docs/second_order.md S1; Randles & Libersky 1996; Bonet & Lok 1999).

For every real particle i, gathered over its neighbours j (reals and wall ghosts, V_j = m_j / rho_j,
grad_i W_ij = F_ij x_ij):

    M_i   = -sum_j V_j F_ij x_ij (x) x_ij          (symmetric, d x d: its upper triangle is summed; ~ identity
                                                    in a full neighbourhood)
    g_i^q =  sum_j V_j (q_j - q_i) grad_i W_ij     (the plain SPH gradient of q)
    grad q_i = M_i^-1 g_i^q,    grad v_i = Gv_i M_i^-1 with Gv_i = sum_j V_j (v_j - v_i) (x) grad_i W_ij
    (grad_v[k, l] = d v_k / d x_l; for q linear, q_j - q_i = -grad q . x_ij gives g_i^q = M_i grad q)

exact for linear fields whatever the disorder. Where M_i is nearly singular (too few or one-sided
neighbours: det M_i below 1e-3 (tr M_i / d)^d) the plain SPH gradient g_i is used instead and the particle is
counted (diagnostics.csv `gradient_fallbacks`). Ghosts then receive their sources' gradients, mirrored
(walls.py `fill_gradients`). Also stores 1 / the local mean spacing, (rho/m)^(1/d), for the close-pair switch.
Gather only (docs/design.md rule 8): no atomics on floats, bitwise deterministic.

When (the `gradients` setting, docs/second_order.md S13): "lagged", the default, has no pass of its own. The
force pass, which loads every neighbour's x, v, m, rho, p and forms grad_i W_ij anyway, also accumulates these
sums (`add_terms`) and stores the gradients of the state it sees (`store`, into `next`); `commit` hands them to
the reals after the pass, and the next step's reconstruction uses them. They are then one step old: the slopes
are off by dt d(grad q)/dt, O(dx^2) in the midpoint values of smooth flow, the order of the reconstruction's own
error, and at shocks the limiter and the pair-range clip bound the states whatever the slopes. Measured: the
same accuracy (MG83, Sod, Gresho, Noh, Sedov, the stability suite) at 0.8x the cost of a step with the pass
(implosion n = 315). Lagged gradients are state: they are permuted with the particles by the cell sort and kept
in snapshots. The first evaluation of a run (at t = 0) runs twice, so that the first step has the initial
state's gradients. "pass": this pass runs before every force pass, on the state of that step.
"""
import taichi as ti

from .tuning import collected_pad, lane_pad
from .passes import in_support, may_interact, pair_h
from .sums import PairSums


@ti.data_oriented
class GradientPass:
    def __init__(self, *, dim, kernel, grid, exact_sums=False, serial=False, uniform_h=False,
                 skip_beyond_support=False, compact=False):
        self.dim, self.kernel, self.grid = dim, kernel, grid
        # True: test the support before the twelve sums (core/tuning.skip_beyond_support); False: branch-free
        self.skip = bool(skip_beyond_support)
        self.uniform_h = bool(uniform_h)  # one h for every particle and the whole run (passes.pair_h)
        self.serial = bool(serial)  # a very small pair count on the CPU: serial (core/loops.py)
        self.pad = lane_pad(grid, "gradient", exact_sums)  # candidate rows padded to the vector width (core/tuning.py)
        self.collected_pad = collected_pad(grid, "gradient", exact_sums)  # the same for for_each_pair's runs
        self.compact = bool(compact)  # the pairs collected first, the sums run over them (for_each_pair)
        # the step's pair list (core/pair_list.py) and this pass's role in it: "record", "replay" or "" (none);
        # Simulation sets them before the first compile
        self.pairs, self.role = None, ""
        vec = ti.types.vector(dim, float)
        self.view = ti.types.struct(x=vec, v=vec, rho=float, p=float, h=float)
        # M is symmetric: its upper triangle, (a, b) with a <= b, summed (3 of 4 sums in 2D, 6 of 9 in 3D)
        self.upper = [(a, b) for a in range(dim) for b in range(a, dim)]
        self.shapes = dict(m=(len(self.upper),), gv=(dim, dim), gp=(dim,), gr=(dim,))
        self.sums = PairSums(exact_sums, self.shapes)
        self.next = None  # lagged gradients: the force pass's results, until `commit` (make_lagged)

    def make_lagged(self, n, pair_fields):
        """Lagged gradients (module docstring): the force pass accumulates this pass's sums (Passes, `lagged`)
        and stores the gradients of the state it sees into `next` (fields like the method's pair fields, for
        n reals, with a fallback flag); `commit` copies them to the reals after the pass, for the next step."""
        self.next = _NextGradients(n, pair_fields)

    @ti.func
    def _hook(self, si: ti.template(), src: ti.template(), j, valid, acc: ti.template()):
        # the padding lanes of the row (valid False, core/tuning.lane_pad) and the candidates beyond the
        # support add exact zeros (fw = 0); `skip`: they are tested out first (docs/performance.md §2)
        x_ij = si.x - self.grid.candidate_x(si.x, src, j, valid)
        r2 = x_ij.dot(x_ij)
        hbar = pair_h(si, src, j, self.uniform_h)
        if ti.static(self.skip):
            if may_interact(self.kernel, r2, hbar):
                self._terms(si, src, j, x_ij, r2, hbar, acc)
        else:
            self._terms(si, src, j, x_ij, r2, hbar, acc)

    @ti.func
    def _near(self, si: ti.template(), src: ti.template(), j):
        return in_support(self.kernel, si, src, j, self.uniform_h)

    @ti.func
    def _terms(self, si: ti.template(), src: ti.template(), j, x_ij, r2, hbar, acc: ti.template()):
        fw = self.kernel.f(r2, hbar)  # 0 beyond the support and for j = i
        self.add_terms(self.sums, acc, si, src.m[j], src.rho[j], src.v[j], src.p[j], x_ij, fw)

    @ti.func
    def add_terms(self, sums: ti.template(), acc: ti.template(), si, m_j, rho_j, v_j, p_j, x_ij, fw):
        """Pair j's terms of M_i, Gv_i, g^p_i and g^rho_i into `acc` of `sums` (this pass's, or the force pass's
        when it accumulates them: lagged gradients, module docstring); grad_i W_ij = fw x_ij."""
        vf = m_j / rho_j * fw
        wx = vf * x_ij
        # -vf (x_a x_b): x_a x_b = x_b x_a in IEEE arithmetic, so a mirror image (axes swapped) gets the same
        # bits in the swapped entries ((vf x_a) x_b would not: the implosion's x <-> y symmetry broke, 8e-5 at n = 41)
        sums.add(acc, "m", ti.Vector([-vf * (x_ij[a] * x_ij[b]) for a, b in ti.static(self.upper)]))
        sums.add(acc, "gv", (v_j - si.v).outer_product(wx))
        sums.add(acc, "gp", (p_j - si.p) * wx)
        sums.add(acc, "gr", (rho_j - si.rho) * wx)

    @ti.func
    def _symmetric(self, upper):
        """The d x d matrix whose upper triangle (row-major, a <= b) is `upper`."""
        m = ti.Matrix.zero(float, self.dim, self.dim)
        for k in ti.static(range(len(self.upper))):
            a, b = ti.static(self.upper[k])
            m[a, b] = upper[k]
            m[b, a] = upper[k]
        return m

    @ti.kernel
    def run(self, reals: ti.template(), ghosts: ti.template()) -> ti.i32:
        """Fill reals.grad_v, grad_p, grad_rho and inv_spacing; returns the number of plain-gradient fallbacks."""
        return self.run_loops(reals, ghosts)

    @ti.func
    def run_loops(self, reals: ti.template(), ghosts: ti.template()):
        fallbacks = 0
        self.sums.reset()
        if ti.static(self.role == "record"):
            self.pairs.prepare_loops(reals)
        ti.loop_config(serialize=self.serial)
        for i in range(reals.n):
            si = self.view(x=reals.x[i], v=reals.v[i], rho=reals.rho[i], p=reals.p[i], h=reals.h[i])
            acc = self.sums.zero()
            if ti.static(self.compact):
                self.grid.for_each_listed_pair(i, si.x, reals, ghosts, self._near, self._hook, si, acc,
                                               self.pairs, self.role, self.collected_pad)
            else:
                self.grid.for_each_candidate(si.x, reals, ghosts, self._hook, si, acc, self.pad)
            fallbacks += self.store(self.sums, acc, reals, i, reals)
        return fallbacks

    @ti.func
    def store(self, sums: ti.template(), acc: ti.template(), reals: ti.template(), i, out: ti.template()):
        """Particle i's gradients from its sums in `acc` of `sums` into out.grad_p[i], grad_rho[i], grad_v[i]
        (renorm[i], if out has it) and out.inv_spacing[i]; returns 1 if M_i could not be inverted (the plain SPH
        gradients are stored), else 0."""
        m = self._symmetric(sums.value(acc, "m"))
        gv = sums.value(acc, "gv")
        gp = sums.value(acc, "gp")
        gr = sums.value(acc, "gr")
        tr = m.trace() / self.dim
        det = m.determinant()
        fallback = 0
        if det > 1e-3 * tr ** self.dim and tr > 0.0:
            inv = m.inverse()
            out.grad_p[i] = inv @ gp
            out.grad_rho[i] = inv @ gr
            out.grad_v[i] = gv @ inv
            if ti.static(hasattr(out, "renorm")):
                out.renorm[i] = inv
        else:  # the plain SPH gradients
            out.grad_p[i] = gp
            out.grad_rho[i] = gr
            out.grad_v[i] = gv
            if ti.static(hasattr(out, "renorm")):
                out.renorm[i] = ti.Matrix.identity(float, self.dim)
            fallback = 1
        out.inv_spacing[i] = ti.pow(reals.rho[i] / reals.m[i], 1.0 / self.dim)
        return fallback

    @ti.kernel
    def commit(self, reals: ti.template()) -> ti.i32:
        """The lagged gradients of the last force pass into the reals' pair fields; returns the number of
        plain-gradient fallbacks among them."""
        return self.commit_loops(reals, True)

    @ti.func
    def commit_loops(self, reals: ti.template(), enabled):
        """commit's loop; with `enabled` False nothing is copied or counted (a thrown-away evaluation)."""
        fallbacks = 0
        ti.loop_config(serialize=self.serial)
        for i in range(reals.n):
            if enabled:
                for name in ti.static(self.next.names):
                    ti.static(reals.pair[name])[i] = ti.static(self.next.fields[name])[i]
                fallbacks += self.next.fallback[i]
        return fallbacks


@ti.data_oriented
class _NextGradients:
    """The force pass's lagged gradients until they are committed: one field per pair field of the method
    (grad_v, grad_p, grad_rho, inv_spacing, renorm), as attributes for GradientPass.store, and a fallback flag."""

    def __init__(self, n, pair_fields):
        from .particles import _extra_fields
        self.names = list(pair_fields)
        placed = _extra_fields(self, pair_fields)  # as attributes, and by name in self.pair
        self.fields = self.pair
        self.fallback = ti.field(ti.i32)
        fb = ti.FieldsBuilder()
        for f in (*placed, self.fallback):
            fb.dense(ti.i, n).place(f)
        self._tree = fb.finalize()
