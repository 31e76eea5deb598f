"""The bench's problems (tisph.studies.bench): each builds (config, initial state, errors(state) -> dict, source)
at a resolution n. The errors are L1_rho, L1_p and L1_v (and the contact blip where a tube has one); the bench
times the run and bench_report charts each L1 against the time.

    mg83, sod      1D tubes (scenes/shock_tube.py, scenes/riemann_1d.py), against the exact Riemann solution
    tube2d         MG83 as a planar problem in a walled 2D box, built here
    implosion      the quarter box at t = 0.05, its lattice diagonal against the exact planar Riemann problem
    implosion-box  the quarter box at t = 0.2, every particle against a grid reference (euler_grid)
    noh, sedov     scenes/noh.py, scenes/sedov.py: the scenes' error_norms (tisph/reports/radial.py)
"""
import functools
from pathlib import Path

import numpy as np

from ..analysis.metrics import tube_errors
from ..lattice import cell_centred
from ..scene import SCENES_DIR, load_scene
from . import run_dir

def scene_named(name):
    """The scene module scenes/<name> (e.g. "implosion.py"), loaded (no Taichi runtime)."""
    return load_scene(SCENES_DIR / name)


def _tube_errors(ex, window, exact):
    """Evaluator of a tube state (1D, or planar 2D: the profile along x) against exact(x, t) -> (rho, v, p),
    with the contact of the ExactRiemann `ex`."""
    return lambda st: tube_errors(st["x"][:, 0], st["rho"], st["p"], st["v"][:, 0], st["h"],
                                  exact(st["x"][:, 0], st["t"]), window, ex.wave_positions(st["t"])["contact"],
                                  ex.p_star)


def _scene_tube(sc, cfg):
    """The tube evaluator of a 1D scene from its hooks: exact, exact_solver, L1_WINDOW."""
    exact = sc.hook("exact", "the bench")
    return _tube_errors(sc.hook("exact_solver", "the bench")(cfg), sc.hook("L1_WINDOW", "the bench"),
                        lambda x, t: exact(cfg, x, t))


def build_mg83(n):
    sc = scene_named("shock_tube.py")
    cfg = sc.resolve([("n", n)])
    return cfg, sc.initial_state(cfg), _scene_tube(sc, cfg), "scene"


def build_sod(n):
    """scenes/riemann_1d.py with problem=sod: [0, 1], walls, (1, 0, 1) | (0.125, 0, 0.1) at x0 = 0.5, equal-mass
    lattice, adaptive h (eta_h 1.5), Gaussian, t = 0.2."""
    sc = scene_named("riemann_1d.py")
    cfg = sc.resolve([("problem", "sod"), ("n", n)])
    return cfg, sc.initial_state(cfg), _scene_tube(sc, cfg), "riemann_1d"


def build_tube2d(n):
    """MG83 as a planar problem: box (-0.6, 0.6) x (0, W), walls on all sides, cell-centred lattices of equal
    mass (spacing d = 0.6/n left, 2d right: density 1 : 0.25), W = 2kd, k = max(4, round(n/30)): the mirror
    walls make the width irrelevant to the flow, but they reflect once, so W must exceed the support (3 h = 7.8 d
    on the right). Adaptive h (eta_h 1.3). The profile along x is compared with the exact 1D solution of
    scenes/shock_tube.py (its states: the exact_solver hook's left and right)."""
    from ..config import SimConfig
    from ..scene import InitialState
    sc = scene_named("shock_tube.py")
    n = 2 * (n // 2)
    d, k = 0.6 / n, max(4, int(round(n / 30)))
    # cell centres in units of the spacing (i + 1/2, j + 1/2), scaled: the spacing is exactly d (2d) on both axes
    unit = lambda counts: cell_centred((0.0, 0.0), counts, counts)[0]  # noqa: E731
    x = np.concatenate([(-0.6, 0.0) + unit((n, 2 * k)) * d, unit((n // 2, k)) * (2 * d)])
    left = x[:, 0] < 0.0
    cfg = SimConfig(dim=2, box_lo=(-0.6, 0.0), box_hi=(0.6, 2 * k * d), walls=(True, True), kernel="gaussian",
                    h_mode="adaptive", eta_h=1.3, n=n, t_end=0.2, cfl=0.3)
    ex = sc.hook("exact_solver", "the bench's tube2d")(cfg)
    init = InitialState(x=x, v=np.zeros_like(x), m=np.full(len(x), d * d),
                        rho=np.where(left, ex.left[0], ex.right[0]), p=np.where(left, ex.left[2], ex.right[2]))
    return cfg, init, _tube_errors(ex, sc.hook("L1_WINDOW", "the bench's tube2d"), ex.sample), "inline"


def build_implosion(n):
    """The quarter box at t = 0.05: the particles of the lattice diagonal (the scene's on_diagonal hook,
    |x - y| < dx/2, which stay on it by symmetry), s = (x + y)/sqrt 2, against the exact_diagonal hook over the window of
    tests/test_implosion.py, s in (0.05, 0.25). The contact of the blip: the planar Riemann problem of the
    initial jump (the diagonal_solver hook, in the mirrored coordinate -s)."""
    sc = scene_named("implosion.py")
    cfg = sc.resolve([("n", n), ("t_end", 0.05)])
    init = sc.initial_state(cfg)
    diagonal = sc.hook("exact_diagonal", "the bench's implosion")
    on_diagonal = sc.hook("on_diagonal", "the bench's implosion")
    ex = sc.hook("diagonal_solver", "the bench's implosion")(cfg)

    def errors(st):
        on, s = on_diagonal(cfg, st["x"])
        return tube_errors(s, st["rho"][on], st["p"][on], st["v"][on].sum(axis=1) / np.sqrt(2.0), st["h"][on],
                           diagonal(cfg, s, st["t"]), (0.05, 0.25), -ex.wave_positions(st["t"])["contact"], ex.p_star)
    return cfg, init, errors, "scene"


IMPLOSION_BOX = dict(t=0.2, cells=300)  # the grid reference of implosion-box: 301^2 cells (the scene makes n odd)
_GRID_CACHE = {"dir": run_dir("bench")}  # where implosion_reference keeps its grid; the bench sets it to its --out


def use_grid_cache(directory):
    """Keep the implosion's grid reference in `directory` (the bench's --out), not in runs/bench/."""
    _GRID_CACHE["dir"] = Path(directory)
    implosion_reference.cache_clear()


@functools.lru_cache(maxsize=None)
def implosion_reference(cells, t):
    """(cell centres, (rho, u, v, p)) of the implosion's grid reference at time t, kept between runs in
    <bench --out>/grid_implosion_<cells>_t<t>.npz (runs/bench/ by default; 301^2 cells to t = 0.2: ~2.5 minutes,
    once)."""
    from ..analysis.euler_grid import cached_grid
    cache = _GRID_CACHE["dir"] / f"grid_implosion_{cells}_t{t:g}.npz"
    cache.parent.mkdir(parents=True, exist_ok=True)
    xc, W, _ = cached_grid(cells, t, str(cache))
    return xc, W


def build_implosion_box(n):
    """The quarter box at t = 0.2, the paper's first still: the shock has reflected off both walls and the corner
    and the reflections have crossed the contact. Every particle against the grid reference (tisph.analysis.
    euler_grid, MUSCL-Hancock and HLLC on 301^2 cells from the scene's own initial state; 201^2 cells differ from
    401^2 by 0.0021 in L1(rho), a sixth of the SPH error at the bench's finest n): L1_rho, L1_p, L1_v = the particle
    means of |rho - rho_grid|, |p - p_grid|, |v - v_grid| (euler_grid.box_errors; docs/second_order.md S18). The
    grid is computed at the first evaluation, not here, and before the bench starts its clock."""
    from ..analysis.euler_grid import box_errors
    sc = scene_named("implosion.py")
    cfg = sc.resolve([("n", n), ("t_end", IMPLOSION_BOX["t"])])

    def reference():
        return implosion_reference(IMPLOSION_BOX["cells"], IMPLOSION_BOX["t"])

    def errors(st):
        e = box_errors(*reference(), st)
        return dict(L1_rho=e["rho"][0], L1_p=e["p"][0], L1_v=e["v"][0])
    errors.prepare = reference
    return cfg, sc.initial_state(cfg), errors, "scene"


def build_radial(scene, l1_key, n):
    """scenes/noh.py (PySPH's set-up, open boundary, t = 0.6; L1_rho over r < 0.4) or scenes/sedov.py (2D, walled,
    t = 0.1; L1_rho = L1_rho_bins, radial shells for r < 1.2 R) at n^2 particles. Errors: the scene's error_norms
    (tisph/reports/radial.py: rho_core, shock radius, peak density, energy), the particle L1 as L1_rho_particles."""
    sc = scene_named(scene)
    cfg, norms = sc.resolve([("n", n), ("stills", "")]), sc.hook("error_norms", "the bench")

    def errors(st, **kw):
        out = dict(norms(cfg, st, **kw))
        out["L1_rho_particles"], out["L1_rho"] = out["L1_rho"], out[l1_key]
        return out
    return cfg, sc.initial_state(cfg), errors, "scene"


# name -> (builder, dim, the scene's n per plan); N spans >= 1.5 decades in the default and full plans
PROBLEMS = {
    "mg83": (build_mg83, 1, dict(quick=(64, 152, 362), default=(64, 152, 362, 861, 2048),
                                 full=(64, 152, 362, 861, 2048, 4864))),
    "sod": (build_sod, 1, dict(quick=(63, 153, 360), default=(63, 153, 360, 864, 2052),
                               full=(63, 153, 360, 864, 2052, 4869))),
    "tube2d": (build_tube2d, 2, dict(quick=(24, 48), default=(24, 48, 96, 180, 310),
                                     full=(24, 48, 96, 180, 310, 480))),
    "implosion": (build_implosion, 2, dict(quick=(15, 25), default=(25, 41, 61, 91, 141),
                                           full=(25, 41, 61, 91, 141, 201))),
    "implosion-box": (build_implosion_box, 2, dict(quick=(), default=(25, 41, 61, 91, 141),
                                                   full=(25, 41, 61, 91, 141, 201))),
    "noh": (functools.partial(build_radial, "noh.py", "L1_rho"), 2,
            dict(quick=(12, 16), default=(12, 16, 24, 36, 50, 70), full=(12, 16, 24, 36, 50, 70, 100))),
    "sedov": (functools.partial(build_radial, "sedov.py", "L1_rho_bins"), 2,  # 104: PySPH's N (the peer's size)
              dict(quick=(24, 32), default=(24, 32, 48, 64, 104, 160), full=(24, 32, 48, 64, 104, 160, 224))),
}


def task_label(r):
    """What a bench task or record was, for the progress lines and the summary: its problem and N. A 3D Sedov
    task's n is particles per side (N = n³; its record keeps that as n_param), a scaling task is the implosion's
    step at N."""
    if r.get("kind") == "sedov3d":
        return f"3D sedov step N={r.get('n_param', r.get('n'))}³"
    if r.get("kind") == "scaling":
        return f"implosion step N={r.get('n')}"
    return f"{r.get('problem')} N={r.get('n')}"
