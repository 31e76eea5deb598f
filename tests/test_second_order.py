"""riemann-muscl (issue 10, docs/second_order.md): linearly exact gradients, the pair limiter, conservation
(test_methods.py covers every registered method), the shock tube, and the fallback for singular gradients."""
import numpy as np
import pytest
import taichi as ti

from tisph.core.simulation import Simulation
from tisph.physics.reconstruction import midpoint_states, ordered_midpoint_states, van_leer
from tisph.scene import SCENES_DIR, load_scene
from tisph.config import SimConfig
from tisph.scene import InitialState
from tisph.lattice import cell_centred


def _jittered(dim, n_side, walls, seed):
    rng = np.random.default_rng(seed)
    x, dx = cell_centred((0.0,) * dim, (1.0,) * dim, n_side)
    x = np.clip(x + rng.uniform(-0.3, 0.3, x.shape) * dx, 1e-9, 1 - 1e-9)
    n = len(x)
    cfg = SimConfig(dim=dim, box_lo=(0.0,) * dim, box_hi=(1.0,) * dim, walls=walls, method="riemann-muscl",
                    n=n_side)
    rho = rng.uniform(0.8, 1.5, n)
    st = InitialState(x=x, v=np.zeros((n, dim)), m=rho * dx[0] ** dim, rho=rho, p=np.ones(n),
                      h=1.3 * dx[0] * (1.0 + 0.2 * rng.uniform(-1, 1, n)))
    return cfg, st


def _impose(sim, rho, p, v, way="pass"):
    """Overwrite rho, p, v (memory order) with the given functions of x, refresh the ghosts, compute the
    gradients `way`: "pass" (the gradient pass) or "force" (the force pass's lagged gradients, committed);
    returns positions and the computed gradients."""
    x = sim.reals.x.to_numpy()
    sim.reals.rho.from_numpy(rho(x))
    sim.reals.p.from_numpy(p(x))
    sim.reals.v.from_numpy(v(x))
    sim.walls.fill_state(sim.reals, sim.ghosts, sim.n_ghosts)
    if way == "pass":
        fallbacks = sim.gradients.run(sim.reals, sim.ghosts)
    else:
        sim.passes.force(sim.reals, sim.ghosts)
        fallbacks = sim.gradients.commit(sim.reals)
    d = sim.reals.to_numpy(("x", "h"))
    return d, {k: getattr(sim.reals, k).to_numpy() for k in ("grad_rho", "grad_p", "grad_v")}, fallbacks


@pytest.mark.parametrize("way", ["pass", "force"])
@pytest.mark.parametrize("dim,n_side", [(2, 24), (3, 14)])
def test_gradients_exact_for_linear_fields_away_from_walls(cpu64, dim, n_side, way):
    # Given a jittered lattice (30 % of the spacing) with varying masses and h, and no walls,
    cfg, st = _jittered(dim, n_side, (False,) * dim, seed=3 + dim)
    sim = Simulation(cfg, st)
    rng = np.random.default_rng(11)
    g_rho, g_p = rng.normal(size=dim), rng.normal(size=dim)
    G = rng.normal(size=(dim, dim))
    # When rho, p and v are linear fields, and the gradients come from the gradient pass or from the force
    # pass (the lagged gradients of the default schedule, core/gradients.py),
    d, grads, fallbacks = _impose(sim, lambda x: 2.0 + x @ g_rho, lambda x: 3.0 + x @ g_p, lambda x: 0.5 + x @ G.T,
                                  way)
    # Then the renormalised gradients (S1) are exact, to 1e-10 relative, for every particle whose kernel
    # support lies inside the box (near the open edges the neighbourhood is one-sided but M^-1 still
    # corrects it as long as M is invertible; only full neighbourhoods are asserted here)
    inner = np.all((d["x"] > 3.0 * d["h"][:, None]) & (d["x"] < 1.0 - 3.0 * d["h"][:, None]), axis=1)
    assert inner.sum() > 5 and fallbacks == 0
    assert np.abs(grads["grad_rho"][inner] - g_rho).max() < 1e-10 * np.abs(g_rho).max()
    assert np.abs(grads["grad_p"][inner] - g_p).max() < 1e-10 * np.abs(g_p).max()
    assert np.abs(grads["grad_v"][inner] - G).max() < 1e-10 * np.abs(G).max()


@pytest.mark.parametrize("way", ["pass", "force"])
def test_gradients_exact_across_a_mirror_wall(cpu64, way):
    # Given walls on x only (at x = 0 and 1) and fields consistent with the mirror: p, rho vary along y only,
    # v_x = a x (odd across the wall, as the reflected ghost velocity), v_y = b y + c (even),
    cfg, st = _jittered(2, 24, (True, False), seed=8)
    sim = Simulation(cfg, st)
    rho = lambda x: 1.5 + 0.7 * x[:, 1]
    p = lambda x: 2.0 - 0.9 * x[:, 1]
    v = lambda x: np.stack([0.8 * x[:, 0], -0.4 * x[:, 1] + 0.1], axis=1)
    # Then near the wall x = 0 (through the ghosts) the gradients are exact too, from either pass: but v_x = a x
    # is odd about x = 0 only, so only the wall x = 0 is consistent; use particles within reach of it
    d, grads, _ = _impose(sim, rho, p, v, way)
    near = (d["x"][:, 0] < 0.5) & (d["x"][:, 1] > 3 * d["h"]) & (d["x"][:, 1] < 1 - 3 * d["h"])
    wall_band = near & (d["x"][:, 0] < 3 * d["h"])
    assert wall_band.sum() > 10
    assert np.abs(grads["grad_rho"][near] - [0.0, 0.7]).max() < 1e-10
    assert np.abs(grads["grad_p"][near] - [0.0, -0.9]).max() < 1e-10
    assert np.abs(grads["grad_v"][near] - [[0.8, 0.0], [0.0, -0.4]]).max() < 1e-10


@ti.kernel
def _limit(q: ti.types.ndarray(), out: ti.types.ndarray()):
    for k in range(q.shape[0]):
        phi = van_leer(q[k, 2], q[k, 3])
        a, b = midpoint_states(q[k, 0], q[k, 1], q[k, 2], q[k, 3], phi)
        c, e = ordered_midpoint_states(q[k, 0], q[k, 1], q[k, 2], q[k, 3], phi)
        out[k, 0] = a
        out[k, 1] = b
        out[k, 2] = phi
        out[k, 3] = c
        out[k, 4] = e


def _run_limit(rows):
    q = np.asarray(rows, float)
    out = np.zeros((len(q), 5))
    _limit(q, out)
    return out


def test_limiter_linear_pair_meets_at_the_midpoint(cpu64):
    # Given pairs in linear fields: q_i - q_j = s_i = s_j (the slope along x_ij),
    rng = np.random.default_rng(2)
    qj, s = rng.normal(size=50), rng.normal(size=50)
    out = _run_limit(np.stack([qj + s, qj, s, s], axis=1))
    # Then Phi = 1 and both sides reconstruct to the same midpoint value (so the jump entering p*_b is 0)
    assert np.allclose(out[:, 2], 1.0, rtol=0, atol=1e-15)
    assert np.allclose(out[:, 0], qj + 0.5 * s, rtol=0, atol=1e-14)
    assert np.abs(out[:, 0] - out[:, 1]).max() < 1e-14  # equal to round-off of |q| ~ 1


def test_limiter_does_not_overshoot_a_step(cpu64):
    # Given a step q_i = 1, q_j = 0.1 with slopes that agree but exceed the jump (steep gradients across a
    # shock), that disagree, or vanish on one side,
    out = _run_limit([[1.0, 0.1, 2.0, 2.0], [1.0, 0.1, 5.0, 0.3], [1.0, 0.1, 1.0, -1.0], [1.0, 0.1, 0.0, 0.9]])
    # Then no reconstructed value leaves [0.1, 1], and opposite or zero slopes give Phi = 0 (first order)
    assert np.all((out[:, :2] >= 0.1) & (out[:, :2] <= 1.0))
    # and the ordered midpoint values never cross: the reconstructed jump keeps the sign of q_i - q_j (a
    # reversed pressure jump turned u* around and cooled a cold particle below u = 0 ahead of the Noh shock),
    # here where both slopes (2.0) exceed the jump (0.9) they meet at the mean
    assert np.all(out[:, 3:] >= 0.1) & np.all(out[:, 3:] <= 1.0)
    assert np.all(out[:, 3] >= out[:, 4])
    assert np.array_equal(out[0, 3:], [0.55, 0.55])
    # (midpoint_states, used where a crossing is harmless, lets them cross there: 0.1 and 1.0)
    assert np.array_equal(out[0, :2], [0.1, 1.0])
    assert out[2, 2] == 0.0 and out[3, 2] == 0.0
    assert np.array_equal(out[2, :2], [1.0, 0.1])
    # and the limiter is symmetric in its arguments and never above 1
    a = _run_limit([[0.0, 0.0, 0.3, 2.0], [0.0, 0.0, 2.0, 0.3]])
    assert a[0, 2] == a[1, 2] and 0 < a[0, 2] < 1


def test_singular_gradient_matrix_falls_back_and_is_counted(cpu64):
    # Given two isolated particles in 2D (each has one neighbour: M_i has rank 1 and cannot be inverted),
    cfg = SimConfig(dim=2, box_lo=(0, 0), box_hi=(1, 1), walls=(False, False), method="riemann-muscl")
    st = InitialState(x=np.array([[0.50, 0.50], [0.52, 0.47]]), v=np.array([[0.3, -0.1], [-0.2, 0.4]]),
                      m=np.array([1e-3, 2e-3]), rho=np.array([1.0, 2.0]), p=np.array([1.0, 0.3]),
                      h=np.array([0.02, 0.025]))
    sim = Simulation(cfg, st)
    # Then both use the plain SPH gradient, are counted, and nothing is NaN
    assert sim.gradient_fallbacks == 2
    for k in ("grad_rho", "grad_p", "grad_v", "a", "du"):
        assert np.all(np.isfinite(getattr(sim.reals, k).to_numpy()))


def _pair_fields(sim):
    return {name: f.to_numpy() for name, f in sim.reals.pair.items()}


def test_lagged_gradients_travel_with_their_particles(cpu64):
    # Given riemann-muscl with lagged gradients (the default) on a walled random 2D state, stepped 12 times,
    from support import random_box_state
    cfg, st = random_box_state(2, 16, seed=7, walls=True, method="riemann-muscl")
    sim = Simulation(cfg, st)
    assert sim.lagged
    for _ in range(12):
        sim.step(sim.dt)
    # When the particles drift (a long drift, 5 dt, so that many cross a cell) and the cell sort runs, as
    # the next step starts, after these gradients were stored by the last force pass,
    before, ident0 = _pair_fields(sim), sim.reals.ident.to_numpy()
    sim.integrator.kick_drift(sim.reals, sim.walls, 5.0 * sim.dt)
    sim._neighbours()
    after, ident1 = _pair_fields(sim), sim.reals.ident.to_numpy()
    # Then the particles moved in memory, and each one's gradients moved with it, bit for bit
    assert not np.array_equal(ident0, ident1)
    where = np.argsort(ident0)[ident1]  # the old memory index of the particle now at each index
    for name in before:
        assert np.array_equal(after[name], before[name][where]), name


def test_lagged_gradients_restart_bit_for_bit(cpu64, tmp_path):
    # Given a riemann-muscl-cg run with exact sums (its lagged gradients and renormalisation are state),
    import dataclasses
    from support import random_box_state
    from tisph.errors import ConfigError
    cfg, st = random_box_state(2, 12, seed=3, walls=True, method="riemann-muscl-cg")
    cfg = dataclasses.replace(cfg, sums="exact")
    a = Simulation(cfg, st)
    for _ in range(5):
        a.step(a.dt)
    snap = a.snapshot()
    for _ in range(5):
        a.step(a.dt)
    # When a new Simulation restores the snapshot taken after 5 steps and steps 5 more,
    b = Simulation(cfg, st)
    b.restore(snap)
    for _ in range(5):
        b.step(b.dt)
    # Then it is the continuous run, bit for bit, gradients included
    for k in ("x", "v", "u", "rho", "a", "du"):
        assert np.array_equal(a.state()[k], b.state()[k]), k
    pa, pb = _pair_fields(a), _pair_fields(b)
    for name in pa:
        assert np.array_equal(pa[name], pb[name]), name
    # and a snapshot without the gradients (gradients=pass, or an older tisph) is refused in one line that
    # names the way out
    with pytest.raises(ConfigError, match="gradients=pass"):
        Simulation(cfg, st).restore({k: v for k, v in snap.items() if not k.startswith("pair_")})


@pytest.mark.slow
def test_shock_tube_second_order_beats_riemann(cpu64):
    # Given MG83 with 1000 equal-mass particles to t = 0.2 (scenes/shock_tube.py defaults),
    from tisph.analysis.metrics import contact_blip, l1_error
    sc = load_scene(SCENES_DIR / "shock_tube.py")
    cfg = sc.resolve()
    res = {}
    for method in ("riemann", "riemann-muscl"):
        sim = Simulation(cfg, sc.initial_state(cfg), method=method)
        sim.run(cfg.t_end)
        st = sim.state()
        x = st["x"][:, 0]
        rho_e, _, _ = sc.hook("exact")(cfg, x, sim.t)
        ex = sc.hook("exact_solver")(cfg)
        blip = contact_blip(x, st["p"], st["h"], ex.wave_positions(sim.t)["contact"], ex.p_star)
        res[method] = (l1_error(x, st["rho"], rho_e, sc.hook("L1_WINDOW")), max(abs(b) for b in blip))
    # Then the second-order method's L1(rho) is below riemann's (measured 0.0010 against 0.0024) and its
    # contact pressure blip stays below 1 % (measured 0.57 %; classic: 8.7 %)
    assert res["riemann-muscl"][0] < res["riemann"][0]
    assert res["riemann-muscl"][1] < 0.01


@pytest.mark.slow
def test_implosion_diagonal_second_order_beats_riemann(cpu64):
    # Given the implosion (scenes/implosion.py) at n = 61 to t = 0.05, the particles on the lattice diagonal x = y
    # (they stay on it by the mirror symmetry), against the exact planar Riemann problem along it, over the window
    # of tests/test_implosion.py: the contact part s in (0.05, 0.09) and the rest (0.09, 0.25), the rarefaction and
    # the plateau (docs/second_order.md S15),
    from tisph.analysis.metrics import l1_error
    sc = load_scene(SCENES_DIR / "implosion.py")
    res = {}
    for method, density in (("riemann", "mass"), ("riemann-muscl", "mass"), ("riemann-muscl", "energy")):
        cfg = sc.resolve([("n", 61), ("density", density)])
        sim = Simulation(cfg, sc.initial_state(cfg), method=method)
        sim.run(0.05)
        st = sim.state()
        on, s = sc.hook("on_diagonal")(cfg, st["x"])
        rho_e = sc.hook("exact_diagonal")(cfg, s, sim.t)[0]
        res[method, density] = [l1_error(s, st["rho"][on], rho_e, w) for w in ((0.05, 0.25), (0.05, 0.09), (0.09, 0.25))]
    print({k: [f"{e:.4f}" for e in v] for k, v in res.items()})
    # Then riemann-muscl's L1(rho) is below riemann's (measured 0.0158 against 0.0217), and so is its error away
    # from the contact (0.0104 against 0.0157): the reconstruction removes the first-order dissipation where the
    # flow is smooth,
    assert res["riemann-muscl", "mass"][0] < res["riemann", "mass"][0]
    assert res["riemann-muscl", "mass"][2] < res["riemann", "mass"][2]
    # and the energy-weighted density at least halves its contact error (measured 0.0081 against 0.0329): eq. (1)
    # smooths the 8:1 jump of the particle masses over the kernel, the energy-weighted sum of the pressure-like
    # m u does not, since the pressure is continuous across a contact (docs/physics.md §2a)
    assert res["riemann-muscl", "energy"][1] < 0.5 * res["riemann-muscl", "mass"][1]


@pytest.mark.slow
def test_gresho_error_falls_faster_than_riemanns(cpu64):
    # Given the Gresho-Chan vortex (scenes/gresho.py, smooth and stationary) at n = 32 and 64 to t = 1, as in
    # the order study (tisph.studies.gresho_order; at t = 0.5 both methods still reduce the error alike, 1.62x:
    # riemann's first-order dissipation shows as it accumulates),
    sc = load_scene(SCENES_DIR / "gresho.py")
    ratio = {}
    for method in ("riemann", "riemann-muscl"):
        err = []
        for n in (32, 64):
            cfg = sc.resolve([("n", n), ("t_end", 1.0)])
            sim = Simulation(cfg, sc.initial_state(cfg), method=method)
            sim.run(cfg.t_end)
            err.append(sc.hook("error_norms")(cfg, sim.state())["L1_vphi"])
        ratio[method] = err[0] / err[1]
    # Then doubling the resolution reduces the second-order method's L1(v_phi) by more than riemann's (a
    # test of order, not of a value: measured 1.94 against 1.50, local orders 0.95 and 0.58)
    assert ratio["riemann-muscl"] > ratio["riemann"] * 1.1


def skip_and_full_states(steps=4):
    """riemann-muscl on a walled random 2D state with exact sums, stepped `steps` times with its force hook
    evaluated for every candidate of the neighbour cells (heavy_pair False) and with the candidates beyond
    the support skipped first (True; methods/base.py `heavy_pair`, core/tuning.py): {skip: state}. Call it in
    a runtime with IEEE arithmetic (fast-math off), as exact sums run: with fast-math the two compiled
    variants of the pass may contract or reassociate differently (measured 2e-16 apart in v)."""
    import dataclasses
    from tisph.core import tuning
    from tisph.physics.methods.riemann_muscl import RiemannMUSCL
    from support import random_box_state
    out, kept, compact = {}, RiemannMUSCL.heavy_pair, tuning.COMPACT
    tuning.COMPACT = False  # the candidate rows (for_each_candidate), where the skip applies
    try:
        for skip in (True, False):
            RiemannMUSCL.heavy_pair = skip
            cfg, state = random_box_state(2, 16, seed=5, walls=True, h_spread=0.2, method="riemann-muscl")
            sim = Simulation(dataclasses.replace(cfg, sums="exact"), state)
            for _ in range(steps):
                sim.step(sim.dt)
            out[skip] = sim.state()
    finally:
        RiemannMUSCL.heavy_pair, tuning.COMPACT = kept, compact
    return out


def test_skipping_candidates_beyond_the_support_changes_no_bit():
    # Given the walled random 2D state with riemann-muscl and exact sums, stepped 4 times with and without the
    # skip of the candidates beyond the support, in a process with IEEE arithmetic (the exact sums' setting),
    from support import differing_fields
    rc, err, differ = differing_fields("f64", "test_second_order", "skip_and_full_states()", [(True, False)],
                                       keys=("x", "v", "u", "rho", "a", "du"))
    assert rc == 0, err
    # Then every field is equal bit for bit: a skipped candidate's terms are exact zeros (the kernel is 0
    # beyond its support and the skip radius is a hair wider), and exact sums do not depend on the order
    assert differ == [], differ


@ti.func
def pair_view(sim: ti.template(), si: ti.template(), src: ti.template(), j):
    """(sj, x_ij, r2, inv_r, hbar, fw) of the pair (i, j) as the force pass forms them (pair views from
    `passes.load`, its pair h, fw = F(r, hbar); inv_r = 0 for r = 0), for probes that call a method's pair hook."""
    sj = sim.passes.load(src, j)
    x_ij = si.x - sj.x
    r2 = x_ij.dot(x_ij)
    hbar = sim.passes.hbar(si, src, j)
    inv_r = ti.select(r2 > 0.0, 1.0 / ti.sqrt(ti.max(r2, 1e-300)), 0.0)
    fw = sim.kernel.f_inv_r(r2, inv_r, hbar)
    return sj, x_ij, r2, inv_r, hbar, fw


@ti.data_oriented
class SelfImageProbe:
    """Sum over each real particle's pairs with its own mirror images (faces, edges, corners) of the method's
    pair hook (dv, du), evaluated as the force pass does (pair views from `passes.load`)."""

    def __init__(self, sim):
        self.sim = sim
        self.dv = ti.Vector.field(sim.dim, float, shape=sim.n)
        self.du = ti.field(float, shape=sim.n)
        self.npairs = ti.field(ti.i32, shape=sim.n)

    @ti.func
    def hook(self, si: ti.template(), src: ti.template(), j, acc: ti.template()):
        if ti.static(src.is_ghost):
            if src.src[j] == acc.i:  # i's own mirror image
                sj, x_ij, r2, inv_r, hbar, fw = pair_view(self.sim, si, src, j)
                if fw != 0.0:
                    dv, du = self.sim.method.force_pair(si, sj, x_ij, r2, inv_r, hbar, fw)
                    acc.dv += dv
                    acc.du += du
                    acc.n += 1

    @ti.kernel
    def run(self, reals: ti.template(), ghosts: ti.template()):
        for i in range(reals.n):
            si = self.sim.passes.load(reals, i)
            acc = ti.Struct(dv=ti.Vector.zero(float, self.sim.dim), du=0.0, n=0, i=i)
            self.sim.grid.for_each_neighbour(si.x, reals, ghosts, self.hook, si, acc)
            k = reals.ident[i]
            self.dv[k], self.du[k], self.npairs[k] = acc.dv, acc.du, acc.n


def test_self_image_pair_is_riemanns_wall_problem(cpu64):
    # Given particles moving in all directions, with random densities and pressures, in a walled 2D box,
    from support import random_box_state
    cfg, state = random_box_state(2, 12, seed=11, walls=True, h_spread=0.2)
    out = {}
    for method in ("riemann", "riemann-muscl", "riemann-muscl-cg"):
        sim = Simulation(cfg, state, method=method)
        probe = SelfImageProbe(sim)
        probe.run(sim.reals, sim.ghosts)
        out[method] = probe.dv.to_numpy(), probe.du.to_numpy(), probe.npairs.to_numpy()
    dv0, du0, n0 = out["riemann"]
    assert n0.sum() > 50  # every particle of the first layers meets its images
    # Then a particle's pairs with its own mirror images give the second-order methods exactly riemann's terms
    # (docs/second_order.md S9: no reconstruction there, riemann-muscl-cg's plain kernel gradient), to the
    # round-off of their different arithmetic (Z = sqrt(gamma p rho) against rho c, w_i - w_j against v_ij.x_ij)
    for method in ("riemann-muscl", "riemann-muscl-cg"):
        dv, du, n = out[method]
        assert np.array_equal(n, n0)
        assert np.allclose(dv, dv0, rtol=0, atol=1e-12 * np.abs(dv0).max()), method
        assert np.allclose(du, du0, rtol=0, atol=1e-12 * np.abs(du0).max()), method


@ti.data_oriented
class CorrectedGradientProbe:
    """Over each real particle's pairs (reals and ghosts) of a riemann-muscl-cg simulation: the smallest
    (dv_cg - dv_muscl) . x_ij / r of the two methods' pair hooks on the same pair views, relative to |dv_muscl|,
    and the number of pairs whose two forces differ (where the corrected gradient acts)."""

    def __init__(self, sim):
        from tisph.physics.methods.riemann_muscl import RiemannMUSCL
        m = sim.method
        self.sim = sim
        self.plain = RiemannMUSCL(dim=m.dim, eos=m.eos, alpha=m.alpha, beta=m.beta, impedance=m.impedance)
        self.lowest = ti.field(float, shape=sim.n)
        self.differ = ti.field(ti.i32, shape=sim.n)

    @ti.func
    def hook(self, si: ti.template(), src: ti.template(), j, acc: ti.template()):
        sj, x_ij, r2, inv_r, hbar, fw = pair_view(self.sim, si, src, j)
        if r2 > 0.0 and fw != 0.0:
            dv_cg, _ = self.sim.method.force_pair(si, sj, x_ij, r2, inv_r, hbar, fw)
            dv_m, _ = self.plain.force_pair(si, sj, x_ij, r2, inv_r, hbar, fw)
            scale = dv_m.norm()
            if scale > 0.0:
                acc.lowest = ti.min(acc.lowest, (dv_cg - dv_m).dot(x_ij) * inv_r / scale)
                if (dv_cg - dv_m).norm() > 1e-9 * scale:
                    acc.differ += 1

    @ti.kernel
    def run(self, reals: ti.template(), ghosts: ti.template()):
        for i in range(reals.n):
            si = self.sim.passes.load(reals, i)
            acc = ti.Struct(lowest=1e30, differ=0)
            self.sim.grid.for_each_neighbour(si.x, reals, ghosts, self.hook, si, acc)
            self.lowest[i], self.differ[i] = acc.lowest, acc.differ


def test_corrected_gradient_never_weakens_the_pair_repulsion(cpu64):
    # Given particles moving in all directions, with random densities, pressures and smoothing lengths, in a
    # walled 2D box, and each pair's riemann-muscl-cg and riemann-muscl terms from the same pair views,
    from support import random_box_state
    cfg, state = random_box_state(2, 12, seed=5, walls=True, h_spread=0.2)
    sim = Simulation(cfg, state, method="riemann-muscl-cg")
    probe = CorrectedGradientProbe(sim)
    probe.run(sim.reals, sim.ghosts)
    lowest, differ = probe.lowest.to_numpy(), probe.differ.to_numpy()
    # Then the corrected gradient acts (the two forces differ in many pairs) but never shortens the pair's
    # repulsion along the line of centres below the plain kernel gradient's (docs/second_order.md S12): with
    # it a pair of mirror particles in the compressed corner gas came to 0.194 dx at n = 321. The bound is
    # round-off (the two hooks' arithmetic differs, 1e-12 of the force).
    assert differ.sum() > 100
    assert lowest.min() > -1e-12
