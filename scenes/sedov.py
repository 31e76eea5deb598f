"""Sedov-Taylor blast, 2D cylindrical (3D spherical: --set geometry=spherical), walled box (problems.md §7).

Energy E = 1 released at the origin in cold gas at rest (rho0 = 1, p0 = 1e-6), gamma = 5/3, t_end = 0.1: the
set-up of PySPH's pysph/examples/gas_dynamics/sedov.py (ndspmhd's initial conditions: 104^2 particles at
spacing 0.01, E = 1 on the central particles, t_end = 0.1). Box [-0.5, 0.5]^d with mirror walls, far from the
shock (R(0.1) = 0.365 in 2D; the 3D default t_end = 0.05 puts it at 0.347). Cell-centred lattice of n^d
particles, symmetric about 0 (even n: none at the origin; odd n: one there, as in ndspmhd's), equal masses, adaptive
h = eta_h (m/rho)^(1/d), starting at eta_h dx: in the evacuated core h grows, so the core keeps expanding
(with constant h its density sticks at the self-contribution m W(0) ~ 0.2 and it kept 30 % of E at t = 0.1,
the shock 7 % behind R(t) at 104^2); the neighbour grid's per-cell reach keeps that from slowing the other
particles (core/neighbours.py, update_reach). `--set h_mode=constant` for the fixed h. The energy goes to the
particles within blast_h h of the origin, weighted by the kernel W(r_i, h) (u_i = p0/((gamma-1) rho0) + E w_i /
(m_i sum w)). The Riemann methods need the two-shock impedances here (docs/physics.md §4a; the default): with
Z = rho c the cold gas (c ~ 1e-3) takes almost no force from the hot core and the hot gas streams through
the lattice in jets (`--set impedance=acoustic` shows it).
Exact (Sedov 1959; tisph.analysis.sedov): R(t) = xi0 (E t^2/rho0)^(1/(d+2)), behind the shock the
strong-shock density rho0 (g+1)/(g-1) = 4 falling to 0 at the centre. Metrics (error_norms): shock radius
(half height of the binned density front) against R(t), peak binned density against (g+1)/(g-1), L1(rho)
over radial shells of dx/2 against the exact shell means for r < 1.2 R, the total energy against E0.
    python -m tisph scenes/sedov.py                                  # n = 104 (PySPH's N), 2 methods
    python -m tisph scenes/sedov.py --set geometry=spherical --n 47  # 3D, 103823 particles, cubic kernel
"""
import numpy as np

from tisph.config import SimConfig

# ---------------------------------------------------------------- configuration
CONFIG = SimConfig(
    dim=2, box_lo=(-0.5, -0.5), box_hi=(0.5, 0.5), walls=(True, True), gamma=5.0 / 3.0,
    method="riemann", methods=("classic", "riemann", "riemann-muscl"), kernel="gaussian",
    h_mode="adaptive", eta_h=1.3, n=104, t_end=0.1, frames=20, cfl=0.3,
    options=dict(
        geometry="cylindrical",  # cylindrical: 2D | spherical: 3D (unless given: t_end 0.05, n 30, cubic, eta_h 1.2)
        boundary="walls",        # walls: mirror walls on every axis | open: none (free edge)
        E=1.0,                   # blast energy (> 0)
        p0=1e-6,                 # pressure of the cold gas
        blast_h=1.0,             # the energy goes to the particles with r < blast_h * h
        r_plot=0.5,              # radial profiles of the report out to r_plot
        stills="0.05,0.1",       # times of the PNG stills and contour panels (must be frame times)
        p_range="0,3",           # colour limits of pressure frames
        rho_range="0,4",         # colour limits of density frames
        res=320,                 # frame resolution in pixels per side (3D: the mid-plane slice)
    ),
)
REPORT = "radial"
RHO0 = 1.0
GEOMETRIES = {"cylindrical": 2, "spherical": 3}
# 3D: the cubic spline with h = 1.2 dx (PySPH's kernel_factor; 58 neighbours, where the Gaussian's 3h support at
# 1.3 dx has 250 and costs about 10x more per step)
DEFAULTS_3D = dict(n=30, t_end=0.05, kernel="cubic", eta_h=1.2, stills="0.05")
L1_REACH = 1.2  # L1 norms over r < 1.2 R(t)


def configure(cfg, given=frozenset()):
    """Geometry -> dim, box, walls (and the 3D defaults of n, t_end, stills unless given); options checked."""
    import dataclasses
    import math
    from tisph.errors import ConfigError
    o = dict(cfg.options)
    if o["geometry"] not in GEOMETRIES:
        raise ConfigError(f"unknown geometry {o['geometry']!r}; choose one of {', '.join(GEOMETRIES)}")
    for key, lo in (("E", 0.0), ("blast_h", 0.0), ("r_plot", 0.0)):
        if not isinstance(o[key], (int, float)) or not math.isfinite(o[key]) or o[key] <= lo:
            raise ConfigError(f"{key} must be a finite number > 0, not {o[key]!r}")
    if not isinstance(o["p0"], (int, float)) or not math.isfinite(o["p0"]) or o["p0"] < 0:
        raise ConfigError(f"p0 must be a finite number >= 0, not {o['p0']!r}")
    dim = GEOMETRIES[o["geometry"]]
    walls = boundary_walls(cfg, given, dim)
    top = dict(dim=dim, box_lo=(-0.5,) * dim, box_hi=(0.5,) * dim, walls=walls)
    if dim == 3:
        top.update({k: v for k, v in DEFAULTS_3D.items() if k != "stills" and k not in given})
        if "stills" not in given:
            o["stills"] = DEFAULTS_3D["stills"]
    return dataclasses.replace(cfg, options=o, **top)


def boundary_walls(cfg, given, dim):
    """The walls per axis from `boundary` (walls | open) and `walls` (if given): an axis asked to be both
    walled and open is a ConfigError; `walls` alone decides per axis."""
    from tisph.errors import ConfigError
    b = cfg.options["boundary"]
    if b not in ("open", "walls"):
        raise ConfigError(f"boundary must be 'open' or 'walls', not {b!r}")
    if "walls" not in given:
        return (b == "walls",) * dim
    walls = tuple(cfg.walls) * (dim if len(cfg.walls) == 1 else 1)
    if len(walls) != dim:
        raise ConfigError(f"walls needs {dim} entries for geometry {cfg.options['geometry']}, got {cfg.walls!r}")
    axis = [a for a in range(dim) if walls[a] != (b == "walls")] if "boundary" in given else []
    if axis:
        raise ConfigError(f"axis {'xyz'[axis[0]]}: walls={str(walls[axis[0]]).lower()} and boundary={b} ask for "
                          f"walls and an open boundary on the same axis; give one")
    return walls


# ---------------------------------------------------------------- initial state
def lattice(cfg):
    """(x, dx): the n^d cell centres of the box."""
    from tisph.lattice import cell_centred
    dim, n = cfg.dim, cfg.n
    x, _ = cell_centred((-0.5,) * dim, (0.5,) * dim, (n,) * dim)
    return 0.5 * (x - x[::-1]), 1.0 / n  # exactly symmetric about 0


def kernel_shape(name, q):
    """W(q h, h) up to its normalisation (which cancels in the deposit's weights)."""
    q = np.asarray(q, float)
    if name == "gaussian":
        return np.where(q < 3.0, np.exp(-q * q), 0.0)
    if name == "gaussian-tc":
        return np.where(q < 3.0, np.exp(-q * q) - np.exp(-9.0) * (10.0 - q * q), 0.0)
    if name == "cubic":
        return np.where(q < 1.0, 1 - 1.5 * q ** 2 + 0.75 * q ** 3, np.where(q < 2.0, 0.25 * (2 - q) ** 3, 0.0))
    return np.where(q < 2.0, (1 - 0.5 * q) ** 4 * (2 * q + 1), 0.0)  # wendland2 (3D form; 2D: same shape)


def initial_state(cfg):
    from tisph.errors import ConfigError
    from tisph.scene import InitialState
    x, dx = lattice(cfg)
    o = cfg.options
    n, dim = len(x), cfg.dim
    h = cfg.eta_h * dx
    m = np.full(n, RHO0 * dx ** dim)
    r = np.sqrt((x * x).sum(axis=1))
    blast = r < o["blast_h"] * h
    if not blast.any():
        raise ConfigError(f"the blast region r < blast_h h = {o['blast_h'] * h:.4g} holds no particle (the "
                          f"nearest is at r = {r.min():.4g}); raise blast_h")
    w = np.where(blast, kernel_shape(cfg.kernel, r / h), 0.0)
    u = np.full(n, o["p0"] / ((cfg.gamma - 1.0) * RHO0)) + o["E"] * w / (m * w.sum())
    return InitialState(x=x, v=np.zeros((n, dim)), m=m, rho=np.full(n, RHO0), u=u, h=np.full(n, h))


# ---------------------------------------------------------------- exact solution and metrics
def solution(cfg):
    from tisph.analysis.sedov import SedovSolution
    return SedovSolution(cfg.gamma, cfg.dim, energy=cfg.options["E"], rho0=RHO0,
                         p_ambient=cfg.options["p0"])


def exact(cfg, r, t):
    """(rho, v_r, p) of the exact solution at radii r (the `exact` hook with x = r); t > 0."""
    return solution(cfg).profile(np.abs(np.asarray(r, float)), t)


def _front(pr):
    """(shock radius, index of the peak shell) of a binned profile: the outermost radius beyond the density
    peak where it falls through (rho0 + peak)/2."""
    from tisph.reports import radial
    k = int(np.nanargmax(pr["rho"]))
    return radial.outer_crossing(pr["r"], pr["rho"], 0.5 * (RHO0 + float(pr["rho"][k])), start=k), k


def error_norms(cfg, state, energy0=None):
    """Against the exact solution at t = state['t'] (R = R(t), rho_s = rho0 (g+1)/(g-1)):
      shock_radius      outermost radius beyond the binned density peak (shells of dx/2) where the profile
                        falls through (rho0 + peak)/2, and shock_radius_error = shock_radius / R - 1
      shock_radius_axis_error, shock_radius_diag_error   the same from the particles within 15 degrees of a
                        lattice axis or diagonal (reports.radial.lattice_cones): the lattice's anisotropy
      r_peak            radius of the peak shell; rho_peak its density, rho_peak_ratio = rho_peak / rho_s
      rho_max_ratio     the largest particle density / rho_s
      L1_rho_bins       volume-weighted L1 of the binned density against the exact shell means, r < 1.2 R
      L1_rho, L1_p, L1_v volume-weighted particle L1 of rho, p, v_r over r < 1.2 R
      energy_error      (sum m (u + v^2/2) - E0) / E0, E0 the initial state's total (or `energy0`)"""
    from tisph.reports import radial
    from tisph.errors import ConfigError
    t = float(state["t"])
    if not t > 0:
        raise ConfigError("the Sedov metrics need t > 0")
    sol = solution(cfg)
    R, rho_s = float(sol.shock_radius(t)), RHO0 * (cfg.gamma + 1.0) / (cfg.gamma - 1.0)
    reach = L1_REACH * R
    dr, r_max = radial.profile_spacing(cfg), float(cfg.options["r_plot"])
    pr = radial.profiles(state, dr, r_max)
    rs, k = _front(pr)
    out = dict(shock_radius=rs, shock_radius_exact=R, shock_radius_error=rs / R - 1.0, r_peak=float(pr["r"][k]),
               rho_peak=float(pr["rho"][k]), rho_peak_ratio=float(pr["rho"][k]) / rho_s,
               rho_max_ratio=float(np.max(np.asarray(state["rho"], float))) / rho_s)
    for name, cone in zip(("axis", "diag"), radial.lattice_cones(state["x"])):
        out[f"shock_radius_{name}_error"] = _front(radial.profiles(state, dr, r_max, cone))[0] / R - 1.0
    ex_bins = radial.exact_shell_means(lambda rr: sol.profile(rr, t), pr["edges"], cfg.dim)[0]
    out["L1_rho_bins"] = radial.l1_bins(pr["edges"], pr["rho"], ex_bins, cfg.dim, reach)
    out.update(radial.particle_errors(state, lambda rr: sol.profile(rr, t), reach))
    if energy0 is None:
        init = initial_state(cfg)
        energy0 = float((init.m * init.u).sum())
    out["energy_error"] = radial.total_energy(state) / energy0 - 1.0
    return out
