"""Noh implosion, 2D cylindrical (3D spherical: --set geometry=spherical), open boundary (problems.md §6).

PySPH's set-up (pysph/examples/gas_dynamics/noh.py): a square lattice of n x n particles on [-1, 1]^2, rho0 = 1,
p0 = 1e-12, gamma = 5/3, every particle moving towards the origin at unit speed, h = 1.5 dx, t_end = 0.6,
n = 100, and no boundary: the lattice edge is a free surface (`boundary=open`: no walls on any axis; a
particle may leave the box, the neighbour grid keeps it in its edge cells, nothing is lost or wrapped). The
free edge cannot reach r < 0.4 by t = 0.6. The lattice is PySPH's: cell centres -1 + (k + 1/2) dx, symmetric
about both axes, no particle at the origin.
Exact (Noh 1987; tisph.analysis.noh): a shock at r_s = t/3 (0.2 at t = 0.6), behind it rho = 16, p = 16/3,
v = 0 (3D: 64, 64/3), ahead rho = 1 + t/r (3D: (1 + t/r)^2). Adaptive h (eta_h = 1.5 = PySPH's h/dx);
`--set h_mode=constant` keeps h = eta_h dx. Artificial conduction (alpha_u = 1 with the approach speed as its
signal speed, tisph/physics/conduction.py) lets the excess heat of the first stagnation leave the centre (Noh's
own remedy for wall heating); `--set conduction=0` runs without it. Metrics (error_norms): mean rho over
r < 0.1 (wall heating), volume-weighted L1 of rho, p, v_r over r < 0.4, shock radius at half height of the jump.
    python -m tisph scenes/noh.py                                   # n = 100, 3 methods, t = 0.6
    python -m tisph scenes/noh.py --set geometry=spherical          # 3D, 20^3 particles (slow: see DEFAULTS_3D)
"""
import numpy as np

from tisph.config import SimConfig

# ---------------------------------------------------------------- configuration
CONFIG = SimConfig(
    dim=2, box_lo=(-1.0, -1.0), box_hi=(1.0, 1.0), walls=(False, False), gamma=5.0 / 3.0,
    method="riemann", methods=("classic", "riemann", "riemann-muscl"), kernel="gaussian",
    h_mode="adaptive", eta_h=1.5, n=100, t_end=0.6, frames=30, cfl=0.3,
    conduction=1.0,  # artificial conduction against wall heating (physics/conduction.py; Noh 1987's own remedy)
    options=dict(
        geometry="cylindrical",  # cylindrical: 2D | spherical: 3D, the cube [-1, 1]^3 (n 20, cubic, eta_h 1.2)
        boundary="open",         # open: no walls (PySPH's free edge) | walls: mirror walls on every axis
        p0=1e-12,                # initial pressure of the cold gas
        u0=1.0,                  # inflow speed
        r_core=0.1,              # the wall-heating metric: mean rho over r < r_core
        r_l1=0.4,                # L1 norms over r < r_l1 (the region the free edge cannot reach by t = 0.6)
        r_plot=0.5,              # radial profiles of the report out to r_plot
        stills="0.2,0.4,0.6",    # times of the PNG stills and the contour panels (must be frame times)
        p_range="0,6",           # colour limits of pressure frames
        rho_range="0,17",        # colour limits of density frames
        res=320,                 # frame resolution in pixels per side
    ),
)
REPORT = "radial"
GEOMETRIES = {"cylindrical": 2, "spherical": 3}
# 3D defaults (unless given): 20^3 particles, the cubic spline with h = 1.2 dx (58 neighbours; the Gaussian's 3h
# support has 4x more). The 64x compression with adaptive h makes 3D slow: the neighbour grid has one cell width,
# the support of the largest h (the free edge's), so a core particle scans ~(4 h_max/h_core)^3 cells' worth.
DEFAULTS_3D = dict(n=20, kernel="cubic", eta_h=1.2)


def configure(cfg, given=frozenset()):
    """Geometry -> dim, box and walls; the boundary option and the walls agree on every axis."""
    import dataclasses
    import math
    from tisph.errors import ConfigError
    o = cfg.options
    if o["geometry"] not in GEOMETRIES:
        raise ConfigError(f"unknown geometry {o['geometry']!r}; choose one of {', '.join(GEOMETRIES)}")
    for key in ("u0", "r_core", "r_l1", "r_plot"):
        if not isinstance(o[key], (int, float)) or not math.isfinite(o[key]) or o[key] <= 0:
            raise ConfigError(f"{key} must be a finite number > 0, not {o[key]!r}")
    if not isinstance(o["p0"], (int, float)) or not math.isfinite(o["p0"]) or o["p0"] < 0:
        raise ConfigError(f"p0 must be a finite number >= 0, not {o['p0']!r}")
    dim = GEOMETRIES[o["geometry"]]
    walls = boundary_walls(cfg, given, dim)
    top = {k: v for k, v in DEFAULTS_3D.items() if k not in given} if dim == 3 else {}
    return dataclasses.replace(cfg, dim=dim, box_lo=(-1.0,) * dim, box_hi=(1.0,) * dim, walls=walls, **top)


def boundary_walls(cfg, given, dim):
    """The walls per axis from `boundary` (open | walls) and `walls` (if given): an axis asked to be both
    walled and open is a ConfigError; `walls` alone decides per axis."""
    from tisph.errors import ConfigError
    b = cfg.options["boundary"]
    if b not in ("open", "walls"):
        raise ConfigError(f"boundary must be 'open' or 'walls', not {b!r}")
    if "walls" not in given:
        return (b == "walls",) * dim
    walls = tuple(cfg.walls)
    if len(walls) == 1:
        walls = walls * dim
    if len(walls) != dim:
        raise ConfigError(f"walls needs {dim} entries for geometry {cfg.options['geometry']}, got {cfg.walls!r}")
    if "boundary" in given:
        axis = [a for a in range(dim) if walls[a] != (b == "walls")]
        if axis:
            a = "xyz"[axis[0]]
            raise ConfigError(f"axis {a}: walls={str(walls[axis[0]]).lower()} and boundary={b} ask for "
                              f"{'walls and an open boundary' if b == 'open' else 'an open boundary and walls'}"
                              f" on the same axis; give one")
    return walls


# ---------------------------------------------------------------- initial state
def lattice(cfg):
    """(x, dx): n^dim cell centres of [-1, 1]^dim (PySPH's mgrid[xmin + dx/2 : xmax : dx])."""
    from tisph.lattice import cell_centred
    dim, n = cfg.dim, cfg.n
    dx = 2.0 / n
    x, _ = cell_centred((-1.0,) * dim, (1.0,) * dim, (n,) * dim)
    return 0.5 * (x - x[::-1]), dx  # exactly symmetric about 0 (particle N-1-i at -x_i)


def initial_state(cfg):
    from tisph.scene import InitialState
    x, dx = lattice(cfg)
    o = cfg.options
    r = np.sqrt((x * x).sum(axis=1))
    v = -o["u0"] * np.where(r[:, None] > 0, x / np.where(r > 0, r, 1.0)[:, None], 0.0)
    v[r == 0, 0] = -o["u0"]  # (odd n puts a particle at the origin: theta = arctan2(0, 0) = 0, as PySPH)
    n = len(x)
    rho = np.ones(n)
    return InitialState(x=x, v=v, m=rho * dx ** cfg.dim, rho=rho, p=np.full(n, float(o["p0"])),
                        h=np.full(n, cfg.eta_h * dx))


# ---------------------------------------------------------------- exact solution and metrics
def solution(cfg):
    from tisph.analysis.noh import NohSolution
    return NohSolution(gamma=cfg.gamma, dim=cfg.dim, rho0=1.0, u0=cfg.options["u0"])


def exact(cfg, r, t):
    """(rho, v_r, p) of the exact solution at radii r (the `exact` hook with x = r)."""
    return solution(cfg).profile(np.abs(np.asarray(r, float)), t)


def radial_density(state, dr, r_max, mask=None):
    from tisph.reports import radial
    pr = radial.profiles(state, dr, r_max, mask)
    return pr["r"], pr["rho"]


def error_norms(cfg, state):
    """rho_core: mean rho of the particles with r < r_core (exact: ((g+1)/(g-1))^d = 16 in 2D) and its ratio
    to the exact; L1_rho, L1_p, L1_v: volume-weighted particle L1 of rho, p, v_r over r < r_l1
    (reports.radial.particle_errors), and L1_rho_r03 over r < 0.3 (PySPH's runner's region);
    shock_radius: the outermost radius where the binned density (shells of dx/2) falls through the middle of
    the exact jump, (rho_post + rho_ahead(r_s))/2 = 10 in 2D, and its relative error against (g-1) u0 t/2;
    shock_radius_axis_error, shock_radius_diag_error: the same from the particles within 15 degrees of a
    lattice axis or diagonal (reports.radial.lattice_cones); escaped: particles outside the box."""
    from tisph.reports import radial
    t, o = float(state["t"]), cfg.options
    sol = solution(cfg)
    x = np.asarray(state["x"], float)
    r = radial.radii(x)
    rho = np.asarray(state["rho"], float)
    core = r < o["r_core"]
    out = dict(rho_core=float(rho[core].mean()) if core.any() else float("nan"))
    out["rho_core_ratio"] = out["rho_core"] / sol.post_shock["rho"]
    out.update(radial.particle_errors(state, lambda rr: sol.profile(rr, t), o["r_l1"]))
    out["L1_rho_r03"] = radial.particle_errors(state, lambda rr: sol.profile(rr, t), 0.3)["L1_rho"]
    g, dr = cfg.gamma, radial.profile_spacing(cfg)
    level = 0.5 * (sol.post_shock["rho"] + ((g + 1.0) / (g - 1.0)) ** (cfg.dim - 1))
    rs = radial.outer_crossing(*radial_density(state, dr, o["r_l1"]), level)
    out.update(shock_radius=rs, shock_radius_exact=float(sol.shock_radius(t)))
    out["shock_radius_error"] = rs / out["shock_radius_exact"] - 1.0 if t > 0 else float("nan")
    for name, cone in zip(("axis", "diag"), radial.lattice_cones(x)):
        r_c = radial.outer_crossing(*radial_density(state, dr, o["r_l1"], cone), level)
        out[f"shock_radius_{name}_error"] = r_c / out["shock_radius_exact"] - 1.0 if t > 0 else float("nan")
    out["escaped"] = int(np.any((x < np.asarray(cfg.box_lo)) | (x > np.asarray(cfg.box_hi)), axis=1).sum())
    return out
