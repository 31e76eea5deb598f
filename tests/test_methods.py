"""Pair physics of every method (physics.md §3-7): antisymmetry, conservation rates, acoustic solver signs."""
import numpy as np
import pytest
import taichi as ti

from tisph.physics.methods import METHODS
from tisph.physics.methods.base import monaghan_phi
from tisph.physics.riemann_solvers import acoustic_star, contact_velocity, split_star_pressure, two_shock_impedances
from tisph.core.simulation import Simulation
from support import random_box_state


def _rates(sim):
    d = sim.reals.to_numpy(("m", "v", "a", "du"))
    m, v, a, du = d["m"], d["v"], d["a"], d["du"]
    mom = (m[:, None] * a).sum(axis=0)
    mom_scale = (m[:, None] * np.abs(a)).sum()
    power = m * ((v * a).sum(axis=1) + du)
    en_scale = (m * (np.abs((v * a).sum(axis=1)) + np.abs(du))).sum()
    return np.abs(mom).max() / mom_scale, abs(power.sum()) / en_scale


@pytest.mark.parametrize("method,dim,n_side,kernel",
                         [(m, d, n, "gaussian") for d, n in ((2, 16), (3, 7)) for m in METHODS]
                         + [(m, 2, 16, "gaussian-tc") for m in ("classic", "riemann")])
def test_conservation_rates(cpu64, method, dim, n_side, kernel):
    # Given random particles (density, pressure, velocity, h all varying) with no walls, with the paper's
    # kernel and with gaussian-tc (its gradient held at the peak near r = 0: a jitter of 0.3 dx puts pairs there),
    cfg, state = random_box_state(dim, n_side, seed=10 + dim, h_spread=0.3, method=method, kernel=kernel)
    # When the force pass runs once,
    sim = Simulation(cfg, state)
    mom, energy = _rates(sim)
    # Then total momentum rate is 0 to round-off (relative to sum m|a|; f64 sums of ~1e3 terms: 1e-13),
    assert mom < 1e-13
    # and the total energy rate is 0 to round-off for the conservative methods, while riemann-paper's
    # per-axis projection (physics.md §6) leaves a clearly non-zero energy rate in 2D and 3D.
    if METHODS[method].conserves_energy:
        assert energy < 1e-13
    else:
        assert energy > 1e-3


@pytest.mark.parametrize("method", list(METHODS))
def test_pair_force_antisymmetric(cpu64, method):
    # Given two particles with different states, When their forces are evaluated,
    # Then m_1 a_1 = -m_2 a_2 (Newton's third law pairwise; round-off 1e-15 relative).
    from tisph.config import SimConfig
    from tisph.scene import InitialState
    cfg = SimConfig(dim=2, box_lo=(0, 0), box_hi=(1, 1), walls=(False, False), method=method)
    st = InitialState(x=np.array([[0.50, 0.50], [0.52, 0.47]]), v=np.array([[0.3, -0.1], [-0.2, 0.4]]),
                      m=np.array([1e-3, 2e-3]), rho=np.array([1.0, 2.0]), p=np.array([1.0, 0.3]),
                      h=np.array([0.02, 0.025]))
    sim = Simulation(cfg, st)
    d = sim.reals.to_numpy(("m", "a"))
    f = d["m"][:, None] * d["a"]
    assert np.abs(f[0]).max() > 0
    assert np.allclose(f[0], -f[1], rtol=0, atol=1e-15 * np.abs(f).max())


@ti.kernel
def _acoustic(out: ti.template(), p_l: float, u_l: float, z_l: float, p_r: float, u_r: float, z_r: float):
    ps, us = acoustic_star(p_l, u_l, z_l, p_r, u_r, z_r)
    out[0] = ps
    out[1] = us
    out[2] = contact_velocity(p_l, u_l, z_l, p_r, u_r, z_r)


def test_acoustic_solver_signs(cpu64):
    out = ti.field(float, shape=3)

    def star(*a):
        _acoustic(out, *a)
        return out.to_numpy()

    # Given equal pressures and impedances: approaching states (u_L > u_R) raise p*, receding lower it
    assert star(1.0, 0.5, 2.0, 1.0, -0.5, 2.0)[0] > 1.0
    assert star(1.0, -0.5, 2.0, 1.0, 0.5, 2.0)[0] < 1.0
    # p_L > p_R at rest pushes the contact towards +e (from L to R), and the reverse
    assert star(2.0, 0.0, 1.0, 1.0, 0.0, 1.0)[1] > 0
    assert star(1.0, 0.0, 1.0, 2.0, 0.0, 1.0)[1] < 0
    # the value: equal Z, p = (1+1)/2 + Z(u_L - u_R)/2 = 1 + 1 = 2; u* = (u_L+u_R)/2 + (p_L-p_R)/(2Z)
    assert np.allclose(star(1.0, 0.5, 2.0, 1.0, -0.5, 2.0)[:2], [2.0, 0.0], rtol=1e-15)
    s = star(3.0, 0.2, 1.5, 1.0, 0.1, 1.5)
    assert np.isclose(s[1], 0.15 + 2.0 / 3.0, rtol=1e-15) and s[1] == s[2]


@ti.kernel
def _two_shock(out: ti.template(), rho_l: float, u_l: float, p_l: float, rho_r: float, u_r: float, p_r: float,
               gamma: float):
    z_l = ti.sqrt(gamma * p_l * rho_l)
    z_r = ti.sqrt(gamma * p_r * rho_r)
    a = 0.25 * (gamma + 1.0)
    zl, zr = two_shock_impedances(z_l, rho_l, z_r, rho_r, p_l - p_r, u_l - u_r, a)
    out[0], out[1] = acoustic_star(p_l, u_l, zl, p_r, u_r, zr)
    out[2], out[3] = acoustic_star(p_l, u_l, z_l, p_r, u_r, z_r)
    # the same pair seen from R (direction reversed: u -> -u, L <-> R)
    zr2, zl2 = two_shock_impedances(z_r, rho_r, z_l, rho_l, p_r - p_l, u_l - u_r, a)
    out[4], out[5] = zl - zl2, zr - zr2


@pytest.mark.parametrize("left,right,tol", [
    ((1.0, 0.0, 20.0), (1.0, 0.0, 1e-6), 0.01),    # hot gas at rest next to cold gas (the Sedov start)
    ((1.0, 1.0, 1e-6), (1.0, -1.0, 1e-6), 1e-5),   # cold streams colliding at 2 (the Noh centre)
    ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 0.25),    # Sod's states: -24 % (acoustic -35 %)
    ((1.0, 0.05, 1.0), (1.0, -0.05, 1.0), 1e-12),  # a weak collision: two equal shocks, the Hugoniot
])
def test_two_shock_star_pressure_is_the_exact_one(cpu64, left, right, tol):
    from tisph.analysis.exact_riemann import ExactRiemann
    gamma = 5.0 / 3.0
    out = ti.field(float, shape=6)
    _two_shock(out, *left, *right, gamma)
    p2, _, pa, _, dzl, dzr = out.to_numpy()
    exact = ExactRiemann(left, right, gamma).p_star
    # Given two states, Then the star pressure with the two-shock impedances (physics.md §4a) is the exact
    # Riemann solution's within tol: exact for two shocks of equal strength (the collisions: the Hugoniot
    # itself, up to p_R), 1 % for the hot-cold start; with a rarefaction of moderate strength (Sod) one
    # fixed-point step leaves -24 %, still closer than the acoustic p*,
    assert abs(p2 / exact - 1.0) < tol
    assert abs(p2 - exact) <= abs(pa - exact)
    if left[2] / right[2] > 1e3 or left[1] - right[1] > 1.0:
        # while the acoustic p* of a cold side is off by orders of magnitude (Z = rho c -> 0)
        assert abs(pa / exact - 1.0) > 0.5
    # and the pair seen from the other side has the same two impedances, bitwise (exact antisymmetry)
    assert dzl == 0.0 and dzr == 0.0


@ti.kernel
def _viscous(out: ti.template(), xi: ti.types.vector(2, float), vi: ti.types.vector(2, float),
             rho: float, c: float, h: float):
    x_ij = xi
    r2 = x_ij.dot(x_ij)
    phi = monaghan_phi(vi, x_ij, r2, h)
    z = rho * c
    p_b = split_star_pressure(1.0, z, 1.0, z, phi) - 1.0  # p*_a = 1 for equal pressures
    out[0] = 2.0 * p_b / (rho * rho)
    out[1] = -1.0 * c * ti.min(phi, 0.0) / rho  # Monaghan Pi, alpha = 1, beta = 0 (physics.md §3)


def test_equal_states_viscous_part_is_monaghan(cpu64):
    # Given equal states on both sides and an approaching pair, Then 2 p*_b/rho^2 = Pi(alpha=1, beta=0)
    # (physics.md §5; identical algebra, so equality to 1e-14 relative)
    out = ti.field(float, shape=2)
    rng = np.random.default_rng(4)
    for _ in range(20):
        x = rng.normal(size=2) * 0.01
        v = -x * rng.uniform(1, 50)  # v_ij . x_ij < 0: approaching
        _viscous(out, x, v, rng.uniform(0.2, 3), rng.uniform(0.5, 2), 0.02)
        a, b = out.to_numpy()
        assert b > 0 and np.isclose(a, b, rtol=1e-14, atol=0)
    _viscous(out, np.array([0.01, 0.0]), np.array([1.0, 0.0]), 1.0, 1.0, 0.02)  # receding: both 0
    assert np.all(out.to_numpy() == 0.0)


@ti.data_oriented
class GhostContactProbe:
    """max over pairs of a real particle and its own mirror ghosts (faces, edges, corners) inside the support
    of |u*| (physics.md §4 with i as L, e = e_ij)."""

    def __init__(self, sim):
        self.sim = sim
        self.out = ti.field(float, shape=sim.n)
        self.npairs = ti.field(ti.i32, shape=sim.n)

    @ti.func
    def hook(self, si: ti.template(), src: ti.template(), j, acc: ti.template()):
        if ti.static(src.is_ghost):
            sj = self.sim.passes.load(src, j)
            x_ij = si.x - sj.x
            r2 = x_ij.dot(x_ij)
            rs = self.sim.kernel.support * 0.5 * (si.h + sj.h)
            if r2 < rs * rs and src.src[j] == acc.i:  # i and its own mirror image(s)
                e = -x_ij / ti.sqrt(r2)
                u = contact_velocity(si.p, si.v.dot(e), si.rho * si.c, sj.p, sj.v.dot(e), sj.rho * sj.c)
                acc.u = ti.max(acc.u, ti.abs(u))
                acc.n += 1

    @ti.kernel
    def run(self, reals: ti.template(), ghosts: ti.template()):
        for i in range(reals.n):
            si = self.sim.passes.load(reals, i)
            acc = ti.Struct(u=0.0, n=0, i=i)
            self.sim.grid.for_each_neighbour(si.x, reals, ghosts, self.hook, si, acc)
            self.out[i] = acc.u
            self.npairs[i] = acc.n


@pytest.mark.parametrize("dim,n_side", [(1, 40), (2, 12), (3, 6)])
def test_real_ghost_pair_has_zero_contact_velocity(cpu64, dim, n_side):
    # Given particles moving in all directions in a walled box (faces, edges and corners),
    cfg, state = random_box_state(dim, n_side, seed=7, walls=True)
    sim = Simulation(cfg, state)
    probe = GhostContactProbe(sim)
    probe.run(sim.reals, sim.ghosts)
    # Then every pair of a particle and its own mirror image has u* = 0 (the wall reflects), to round-off of |v| ~ 0.5
    assert probe.npairs.to_numpy().sum() > 0
    assert probe.out.to_numpy().max() < 1e-14


@ti.data_oriented
class PairProbe:
    """Evaluate a method's force_pair and the reference formulas of tisph.riemann_solvers on given pairs."""

    def __init__(self, method, dim=2):
        self.method, self.dim = method, dim
        vec = ti.types.vector(dim, float)
        self.view = ti.types.struct(x=vec, v=vec, m=float, rho=float, p=float, c=float, h=float)

    @ti.kernel
    def run(self, st: ti.types.ndarray(), out: ti.types.ndarray()):
        for k in range(st.shape[0]):
            si = self.view(x=ti.Vector([st[k, 0], st[k, 1]]), v=ti.Vector([st[k, 2], st[k, 3]]), m=st[k, 4],
                           rho=st[k, 5], p=st[k, 6], c=st[k, 7], h=st[k, 8])
            sj = self.view(x=ti.Vector([st[k, 9], st[k, 10]]), v=ti.Vector([st[k, 11], st[k, 12]]),
                           m=st[k, 13], rho=st[k, 14], p=st[k, 15], c=st[k, 16], h=st[k, 17])
            x_ij = si.x - sj.x
            r2 = x_ij.dot(x_ij)
            hbar = 0.5 * (si.h + sj.h)
            fw = -1.7  # any F: both sides are linear in it
            dv, du = self.method.force_pair(si, sj, x_ij, r2, 1.0 / ti.sqrt(r2), hbar, fw)
            e = -x_ij / ti.sqrt(r2)
            z_i = si.rho * si.c
            z_j = sj.rho * sj.c
            phi = monaghan_phi(si.v - sj.v, x_ij, r2, hbar)
            p_split = split_star_pressure(si.p, z_i, sj.p, z_j, phi)
            p_ac, u_star = acoustic_star(si.p, si.v.dot(e), z_i, sj.p, sj.v.dot(e), z_j)
            grad = fw * x_ij
            out[k, 0] = dv[0]
            out[k, 1] = dv[1]
            out[k, 2] = du
            out[k, 3] = -2.0 * sj.m * p_split / (si.rho * sj.rho) * grad[0]
            out[k, 4] = -2.0 * sj.m * p_split / (si.rho * sj.rho) * grad[1]
            out[k, 5] = 2.0 * sj.m * p_split / (si.rho * sj.rho) * (si.v - u_star * e).dot(grad)
            out[k, 6] = -2.0 * sj.m * p_ac / (si.rho * sj.rho) * grad[0]
            out[k, 7] = 2.0 * sj.m * p_ac / (si.rho * sj.rho) * (si.v - u_star * e).dot(grad)


def test_inlined_pair_terms_equal_the_solver_functions(cpu64):
    # Given random pairs, When riemann and riemann-acoustic evaluate their (one-division) pair terms,
    # Then they equal eqs. (17)-(18) built from tisph.riemann_solvers' p*, u* to round-off (1e-13 relative)
    rng = np.random.default_rng(5)
    k = 200
    st = np.zeros((k, 18))
    for off in (0, 9):
        st[:, off:off + 2] = rng.uniform(0, 0.05, (k, 2))
        st[:, off + 2:off + 4] = rng.normal(size=(k, 2))
        st[:, off + 4] = rng.uniform(0.5, 2, k) * 1e-3
        st[:, off + 5:off + 8] = rng.uniform(0.2, 3, (k, 3))
        st[:, off + 8] = rng.uniform(0.01, 0.02, k)
    from tisph.physics.eos import IdealGas
    for name, cols in (("riemann", (3, 4, 5)), ("riemann-acoustic", (6, None, 7))):
        method = METHODS[name](dim=2, eos=IdealGas(1.4))
        out = np.zeros((k, 8))
        PairProbe(method).run(st, out)
        if name == "riemann":
            ref = out[:, 3:6]
        else:
            # the y-component follows from x: grad = fw x_ij, so dv_y / dv_x = x_ij[1] / x_ij[0]
            ratio = (st[:, 1] - st[:, 10]) / (st[:, 0] - st[:, 9])
            ref = np.stack([out[:, 6], out[:, 6] * ratio, out[:, 7]], axis=1)
        got = out[:, :3]
        assert np.allclose(got, ref, rtol=1e-12, atol=1e-13 * np.abs(ref).max())
