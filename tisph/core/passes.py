"""The few generic kernels of a step: density (+ EOS), smoothing length, force, and pair counting.

Each particle gathers over its own neighbours (docs/design.md rule 8: no float atomics, bitwise deterministic). The
pair loops are branch-free: kernels return exactly 0 beyond their support, so every candidate is evaluated
and masked arithmetically, which lets LLVM vectorise the loop (docs/performance.md §2). One force kernel serves every
method: the method contributes only its `force_pair` hook.
"""
import taichi as ti

from ..backend import float_bits_int
from ..physics import density as density_estimate
from ..physics.conduction import conduction_du
from .tuning import collected_pad, lane_pad, skip_beyond_support
from .sums import PairSums

# False: the density pass keeps its candidate rows at constant h and records nothing, as before the pair list
# (benchmarks/ab_pairlist.py compares the two ways)
DENSITY_COLLECTS = True


@ti.func
def pair_h(si: ti.template(), src: ti.template(), j, uniform: ti.template()):
    """hbar_ij = (h_i + h_j)/2 (physics.md §1). With one h for every particle and the whole run (`uniform`:
    constant h, equal initial h; ghosts copy their sources' h) that is h_i exactly, which the compiler can then
    take out of the neighbour loop with everything computed from it (1/h, the kernel's normalisation, the
    support): the same bits, density pass +14-20 %, force +5-12 % (benchmarks/NOTES.md)."""
    return si.h if ti.static(uniform) else 0.5 * (si.h + src.h[j])


@ti.func
def may_interact(kernel: ti.template(), r2, hbar):
    """r2 inside the kernel's support at hbar, tested a hair wide (1e-6), so that skipping the pairs that fail
    it never drops a pair with F != 0 and the sums keep their bits (the costly hooks skip with it)."""
    rs = kernel.support * hbar * (1.0 + 1e-6)
    return r2 < rs * rs


@ti.func
def in_support(kernel: ti.template(), si: ti.template(), src: ti.template(), j, uniform: ti.template()):
    """j of set src inside i's support at hbar_ij, a hair wide (may_interact): the test by which the pair passes
    keep their pairs (CellGrid.for_each_pair)."""
    d = si.x - src.x[j]
    return may_interact(kernel, d.dot(d), pair_h(si, src, j, uniform))


@ti.data_oriented
class Passes:
    def __init__(self, *, dim, kernel, eos, method, grid, adaptive_h=False, eta_h=1.3, exact_sums=False,
                 serial=False, uniform_h=False, density="mass", conduction=0.0, conduction_speed="velocity",
                 compact=False, lagged=None):
        """`serial`: the pair passes run serially (a very small pair count on the CPU, core/loops.py);
        `uniform_h`: every particle has the same h for the whole run (see `hbar`); `density`: the density
        estimate, one of tisph.config.DENSITIES (physics/density.py); `conduction` > 0: the artificial
        conduction of physics/conduction.py with alpha_u = conduction and the signal speed `conduction_speed`;
        `compact`: the pair loops collect the pairs inside the support before running their hooks
        (CellGrid.for_each_pair; core/tuning.compact_pairs says where); `lagged`: the GradientPass whose sums the
        force pass accumulates for the next step (lagged gradients, core/gradients.py), or None."""
        self.dim, self.kernel, self.eos, self.method, self.grid = dim, kernel, eos, method, grid
        self.serial = bool(serial)
        self.uniform_h = bool(uniform_h)
        self.energy_density = density == "energy"  # energy-weighted density sum (physics/density.py)
        self.adaptive_h, self.eta_h = bool(adaptive_h), float(eta_h)
        vec = ti.types.vector(dim, float)
        self.conduction, self.conduction_speed = float(conduction), conduction_speed
        self.extra = dict(method.pair_fields())  # per-particle fields the method's pair hook reads
        if self.conduction > 0.0:
            self.extra["u"] = float  # the conduction term reads u_j (reals and ghosts have the field)
        # `needs_pair_ids`: the view also carries src_id, the memory index of the real particle behind it (a
        # ghost's source), so that a pair hook can tell a particle's own mirror image (riemann-muscl)
        self.pair_ids = bool(getattr(method, "needs_pair_ids", False))
        ids = dict(src_id=ti.i32) if self.pair_ids else {}
        self.view = ti.types.struct(x=vec, v=vec, m=float, rho=float, p=float, c=float, h=float, **self.extra,
                                    **ids)
        self.bits = float_bits_int()
        # candidate rows padded to the vector width on the CPU, the padding lanes placed far away (core/tuning.py)
        self.pad, self.force_pad = lane_pad(grid, "density", exact_sums), lane_pad(grid, "force", exact_sums)
        self.collected_force_pad = collected_pad(grid, "force", exact_sums)  # the same for for_each_pair's runs
        # a costly hook: test the support first, where that is faster (core/tuning.py)
        self.skip = skip_beyond_support(method)
        # True: the pairs inside the support collected first, the hooks run over them (for_each_pair;
        # core/tuning.compact_pairs)
        self.compact = bool(compact)
        # the step's pair list (core/pair_list.py) and the density and force passes' roles in it: "record" (the
        # density pass, the step's first), "replay" or "" (none); Simulation sets them before the first compile
        self.pairs, self.density_role, self.force_role = None, "", ""
        # the density pass collects too, as the step's first collecting pass: it records the pairs for the later
        # passes (core/pair_list.py). Its hook is cheap, so collecting alone cost more than the candidate rows at
        # constant h (implosion n = 81, t = 0.3, one thread: 6.4-7.0 -> 9.1-10.1 ms; seventeenth session), but the
        # force pass's walk that it saves is more: n = 315 riemann 84.9 -> 74.1 ms a step, classic 70.7 -> 61.5,
        # riemann-muscl 139.7 -> 125.4; n = 81 exact sums, one thread 4-8 % (benchmarks/NOTES.md, nineteenth session)
        self.compact_density = self.compact and (DENSITY_COLLECTS or grid.variable_reach)
        # the neighbour sums (core/sums.py: float, or order-independent fixed point for exact_sums)
        self.rho_sum = PairSums(exact_sums, dict(rho=()))
        self.lagged = lagged
        self.lag = lagged is not None  # (a flag: Taichi's static conditions take no `is not`)
        force_shapes = dict(a=(dim,), du=(), **(lagged.shapes if lagged is not None else {}))
        self.force_sum = PairSums(exact_sums, force_shapes, extra=dict(vsig=self.bits))

    @ti.func
    def load(self, s: ti.template(), j):
        """The pair-loop view of particle j of set s (reals or ghosts share these field names), with the
        method's own pair fields (and src_id, if the method asks for it)."""
        out = self.view(x=s.x[j], v=s.v[j], m=s.m[j], rho=s.rho[j], p=s.p[j], c=s.c[j], h=s.h[j],
                        **{name: ti.static(self._extra_field(s, name))[j] for name in self.extra})
        if ti.static(self.pair_ids):
            out.src_id = self._source_index(s, j)
        return out

    @ti.func
    def _source_index(self, s: ti.template(), j):
        """j for a real particle, the memory index of its source for a ghost."""
        k = j
        if ti.static(s.is_ghost):
            k = s.src[j]
        return k

    def _extra_field(self, s, name):
        """The field of `s` behind the view's extra member `name`: the method's pair fields live in s.pair."""
        return s.u if name == "u" else s.pair[name]

    @ti.func
    def hbar(self, si: ti.template(), src: ti.template(), j):
        return pair_h(si, src, j, self.uniform_h)

    # ------------------------------------------------------------------ density, eq. (1)
    @ti.func
    def _density_hook(self, si: ti.template(), src: ti.template(), j, valid, acc: ti.template()):
        d = si.x - self.grid.candidate_x(si.x, src, j, valid)
        wgt = src.m[j]
        if ti.static(self.energy_density):  # u is loaded only for this density
            wgt = density_estimate.energy_weight(wgt, src.u[j])
        self.rho_sum.add(acc, "rho", wgt * self.kernel.w(d.dot(d), self.hbar(si, src, j)))

    @ti.kernel
    def density(self, reals: ti.template(), ghosts: ti.template()):
        """rho_i = sum_j m_j W(x_ij, hbar_ij) over all neighbours, i itself and wall ghosts included (eq. 1;
        or its energy-weighted form, physics/density.py); then p_i (eq. 19) and c_i from the current u_i."""
        self.density_loops(reals, ghosts)

    @ti.func
    def density_loops(self, reals: ti.template(), ghosts: ti.template()):
        self.rho_sum.reset()
        if ti.static(self.density_role == "record"):
            self.pairs.prepare_loops(reals)
        ti.loop_config(serialize=self.serial)
        for i in range(reals.n):
            si = self.view(x=reals.x[i], h=reals.h[i])
            acc = self.rho_sum.zero()
            if ti.static(self.compact_density):
                self.grid.for_each_listed_pair(i, si.x, reals, ghosts, self._near, self._density_hook, si, acc,
                                               self.pairs, self.density_role, 1)
            else:
                self.grid.for_each_candidate(si.x, reals, ghosts, self._density_hook, si, acc, self.pad)
            rho = density_estimate.from_sum(self.energy_density, self.rho_sum.value(acc, "rho"), reals.u[i])
            p = self.eos.pressure(rho, reals.u[i])
            reals.rho[i] = rho
            reals.p[i] = p
            reals.c[i] = self.eos.sound_speed(rho, p)

    @ti.kernel
    def finish_step(self, reals: ti.template(), integrator: ti.template(), cfl: float,
                    h_max: ti.template(), h_min: ti.template()) -> float:
        """After the force pass: the next CFL time step (returned), then, for adaptive h (physics.md §1),
        h_i = eta_h (m_i / rho_i)^(1/dim) from the latest summation density, its maximum into h_max and its
        minimum into h_min."""
        return self.finish_step_loops(reals, integrator, cfl, h_max, h_min)

    @ti.func
    def finish_step_loops(self, reals: ti.template(), integrator: ti.template(), cfl, h_max: ti.template(),
                          h_min: ti.template()):
        dt = ti.math.inf
        ti.loop_config(serialize=self.grid.serial)  # small N: serial (core/loops.py)
        for i in range(reals.n):
            ti.atomic_min(dt, integrator.cfl_dt_i(reals, i, cfl))
        if ti.static(self.adaptive_h):
            h_max[None] = 0.0
            h_min[None] = ti.math.inf
            ti.loop_config(serialize=self.grid.serial)  # small N: serial (core/loops.py)
            for i in range(reals.n):
                h = self.eta_h * ti.pow(reals.m[i] / reals.rho[i], 1.0 / self.dim)
                reals.h[i] = h
                ti.atomic_max(h_max[None], h)
                ti.atomic_min(h_min[None], h)
        return dt

    # ------------------------------------------------------------------ forces, eqs. (2)-(3) or (17)-(18)
    @ti.func
    def _force_hook(self, si: ti.template(), src: ti.template(), j, valid, acc: ti.template()):
        xj = self.grid.candidate_x(si.x, src, j, valid)
        if ti.static(self.skip):
            # a costly hook (a second-order method): skip the candidates beyond the support before loading the
            # pair's fields (about half of them, docs/performance.md §2)
            d = si.x - xj
            if may_interact(self.kernel, d.dot(d), self.hbar(si, src, j)):
                self._force_terms(si, src, j, xj, acc)
        else:
            self._force_terms(si, src, j, xj, acc)

    @ti.func
    def _force_terms(self, si: ti.template(), src: ti.template(), j, xj, acc: ti.template()):
        sj = self.load(src, j)
        sj.x = xj
        x_ij = si.x - sj.x
        r2 = x_ij.dot(x_ij)
        hbar = self.hbar(si, src, j)
        inv_r = ti.select(r2 > 0.0, 1.0 / ti.sqrt(ti.select(r2 > 0.0, r2, 1.0)), 0.0)
        fw = self.kernel.f_inv_r(r2, inv_r, hbar)  # grad_i W_ij = fw x_ij; exactly 0 beyond the support
        inside = (r2 > 0.0) & (fw != 0.0)  # neighbours j != i inside the support
        dv, du = self.method.force_pair(si, sj, x_ij, r2, inv_r, hbar, fw)
        if ti.static(self.lag):  # the next step's gradients, from the loads and fw of this pair
            self.lagged.add_terms(self.force_sum, acc, si, sj.m, sj.rho, sj.v, sj.p, x_ij, fw)
        if ti.static(self.conduction > 0.0):
            du += conduction_du(self.conduction_speed, self.conduction, sj.m, si.u, sj.u, si.rho, sj.rho,
                                si.p - sj.p, si.v - sj.v, x_ij, r2, inv_r, fw)
        self.force_sum.add(acc, "a", dv)
        self.force_sum.add(acc, "du", du)
        # signal velocity (Monaghan 1997; physics.md §9): v_sig = c_i + c_j - 3 min(0, v_ij.x_ij/r), over neighbours
        # j != i inside the support. Max as an integer max of the (non-negative) IEEE bit pattern, which
        # vectorises where a float max reduction does not (docs/performance.md §2).
        w = (si.v - sj.v).dot(x_ij) * inv_r
        vs = ti.select(inside, si.c + sj.c - 3.0 * ti.min(0.0, w), 0.0)
        vb = ti.bit_cast(vs, self.bits)
        acc.vsig = ti.select(vb > acc.vsig, vb, acc.vsig)

    @ti.kernel
    def force(self, reals: ti.template(), ghosts: ti.template()):
        """dv_i/dt, du_i/dt from the method's pair hook, and max_j v_sig,ij for the time step."""
        self.force_loops(reals, ghosts)

    @ti.func
    def _near(self, si: ti.template(), src: ti.template(), j):
        return in_support(self.kernel, si, src, j, self.uniform_h)

    @ti.func
    def force_loops(self, reals: ti.template(), ghosts: ti.template()):
        self.force_sum.reset()
        ti.loop_config(serialize=self.serial)
        for i in range(reals.n):
            si = self.load(reals, i)
            acc = self.force_sum.zero()
            if ti.static(self.compact):
                self.grid.for_each_listed_pair(i, si.x, reals, ghosts, self._near, self._force_hook, si, acc,
                                               self.pairs, self.force_role, self.collected_force_pad)
            else:
                self.grid.for_each_candidate(si.x, reals, ghosts, self._force_hook, si, acc, self.force_pad)
            reals.a[i] = self.force_sum.value(acc, "a")
            reals.du[i] = self.force_sum.value(acc, "du")
            reals.vsig[i] = ti.bit_cast(acc.vsig, float)
            if ti.static(self.lag):
                self.lagged.next.fallback[i] = self.lagged.store(self.force_sum, acc, reals, i, self.lagged.next)

    # ------------------------------------------------------------------ statistics
    @ti.func
    def _pair_count_hook(self, si: ti.template(), src: ti.template(), j, acc: ti.template()):
        d = si.x - src.x[j]
        r2 = d.dot(d)
        rs = self.kernel.support * self.hbar(si, src, j)
        acc += ti.select((r2 < rs * rs) & (r2 > 0.0), 1, 0)

    @ti.kernel
    def count_pairs(self, reals: ti.template(), ghosts: ti.template()) -> ti.i64:
        """The number of ordered pairs (i, j != i) inside the support (reals i, reals and ghosts j): the pair
        interactions each pass evaluates (throughput metric, problems.md §4). An integer sum: exact in any
        order."""
        total = ti.i64(0)
        for i in range(reals.n):
            si = self.view(x=reals.x[i], h=reals.h[i])
            cnt = 0
            self.grid.for_each_neighbour(si.x, reals, ghosts, self._pair_count_hook, si, cnt)
            total += cnt
        return total

    @ti.func
    def _nearest_hook(self, si: ti.template(), src: ti.template(), j, acc: ti.template()):
        if ti.static(not src.is_ghost):  # pairs of real particles only (a particle's own wall image is not one)
            d = si.x - src.x[j]
            r2 = d.dot(d)
            acc = ti.min(acc, ti.select(j != si.h_index, r2, ti.math.inf))

    @ti.kernel
    def nearest(self, reals: ti.template(), ghosts: ti.template()) -> float:
        """The squared distance between the closest two real particles within the neighbour grid's reach (inf
        if none): the particle-clumping diagnostic (docs/clumping.md). A minimum: exact in any order."""
        best = ti.math.inf
        for i in range(reals.n):
            si = ti.Struct(x=reals.x[i], h_index=i)
            r2 = ti.math.inf
            self.grid.for_each_neighbour(si.x, reals, ghosts, self._nearest_hook, si, r2)
            ti.atomic_min(best, r2)
        return best

