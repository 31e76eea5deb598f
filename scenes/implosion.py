"""Sealed-box implosion of Hui, Li & Li (1999), 2D, reflecting walls (the paper's §4.2, figures 5-8).

Canonical quarter box [0, 0.3]^2 (Liska & Wendroff 2003, §4.7): rho = 1, p = 1 where x + y > 0.15, rho = 0.125,
p = 0.14 elsewhere, v = 0, gamma = 1.4, walls on all four sides. `geometry=full` runs the paper's box
[0, 0.6]^2 with the low state inside the diamond |x - 0.3| + |y - 0.3| < 0.15 (each quadrant of it is the
canonical problem). Cell-centred square lattice of n x n particles (2n x 2n for the full box), symmetric
under x <-> y; n must be odd so that no particle sits on the diaphragm x + y = 0.15 (an even n is raised by
one, and meta.json records the n used). Constant h = h_factor dx. Kernel: the paper's Gaussian with the
Thomas & Couchman gradient (`gaussian-tc`: W unchanged, |grad W| held at its peak for r < h/sqrt(2)), which
stops light particles in the compressed corner from collapsing onto each other (docs/clumping.md); the
paper's exact set-up is `--set kernel=gaussian`. Density: the paper's eq. (1) by default, which reproduces the
paper's figures (classic's pressure error at the contact); `--set density=energy` (tisph/physics/density.py,
docs/physics.md §2a) keeps the pressure smooth and the density sharp at the contact between the two gases
(8:1 masses on one lattice), where eq. (1) smooths the density jump over the kernel: the early diagonal
error falls 1.3-1.9x (riemann-muscl 1.8x, docs/second_order.md S15) and classic's contact pressure error goes. The shock runs into the corner, reflects,
and drives a jet along the diagonal; the flow stays symmetric about x = y, bitwise: the neighbour sums are
order-independent fixed-point sums and the arithmetic IEEE (`sums = "exact"`, tisph/core/sums.py; docs/symmetry.md),
since float sums seed an asymmetry at round-off that the unstable contact grows to 1e-7 by t = 0.6 at
n = 161. `--set sums=float` runs the plain float sums with fast-math, 1.4x faster a step.
Default (n = 81, 3 methods, t_end = 0.6, 30 frames) runs in a few minutes on 2 cores:
    python -m tisph scenes/implosion.py
Canonical end time:  python -m tisph scenes/implosion.py --t-end 2.5
"""
import numpy as np

from tisph.config import SimConfig

# ---------------------------------------------------------------- configuration
CONFIG = SimConfig(
    dim=2, box_lo=(0.0, 0.0), box_hi=(0.3, 0.3), walls=(True, True), gamma=1.4,
    method="riemann", methods=("classic", "riemann", "riemann-paper"), kernel="gaussian-tc",
    h_mode="constant", sums="exact", n=81, t_end=0.6, frames=30, cfl=0.3,
    options=dict(
        geometry="quarter",    # quarter: [0, 0.3]^2 (canonical, default) | full: [0, 0.6]^2 with the diamond
        h_factor=1.3,          # h = h_factor * dx (constant)
        stills="0.2,0.4,0.6",  # times of the PNG stills and of the paper's figures (must be frame times)
        p_range="0.1,1.6",     # colour limits of pressure frames (fixed per run, so frames compare)
        rho_range="0.1,1.25",  # colour limits of density frames
        res=320,               # frame resolution in pixels per side
    ),
)
REPORT = "implosion"
HIGH = (1.0, 0.0, 1.0)     # rho, v, p outside the diamond
LOW = (0.125, 0.0, 0.14)   # inside
GEOMETRIES = ("quarter", "full")


def geometry(cfg):
    """(box_lo, box_hi, particles per side) of the chosen geometry."""
    from tisph.errors import ConfigError
    g = cfg.options["geometry"]
    if g not in GEOMETRIES:
        raise ConfigError(f"unknown geometry {g!r}; choose one of {', '.join(GEOMETRIES)}")
    n = cfg.n + (cfg.n + 1) % 2  # odd: no particle on the diaphragm
    return ((0.0, 0.0), (0.3, 0.3), n) if g == "quarter" else ((0.0, 0.0), (0.6, 0.6), 2 * n)


def configure(cfg, given=frozenset()):
    """The run config after scene options are applied (the box follows the geometry); the scene's own
    options are checked (a ConfigError names the bad one)."""
    import dataclasses
    import math
    from tisph.errors import ConfigError
    from tisph.output.frames import parse_floats
    lo, hi, _ = geometry(cfg)
    hf = cfg.options["h_factor"]
    if not isinstance(hf, (int, float)) or not math.isfinite(hf) or hf <= 0:
        raise ConfigError(f"h_factor must be a finite number > 0, not {hf!r}")
    for key in ("res", "frame_px"):
        if key in cfg.options and (not isinstance(cfg.options[key], int) or not 16 <= cfg.options[key] <= 8192):
            raise ConfigError(f"{key} must be a whole number of pixels in 16..8192, not {cfg.options[key]!r}")
    stills = parse_floats(cfg.options["stills"], "stills")
    if any(not math.isfinite(t) or t < 0 for t in stills):
        raise ConfigError(f"stills must be times >= 0, not {cfg.options['stills']!r}")
    for key in ("p_range", "rho_range"):
        lim = parse_floats(cfg.options[key], key)
        if len(lim) != 2 or not all(math.isfinite(v) for v in lim) or lim[0] >= lim[1]:
            raise ConfigError(f"{key} must be two finite numbers lo,hi with lo < hi, not {cfg.options[key]!r}")
    return dataclasses.replace(cfg, box_lo=lo, box_hi=hi)


# ---------------------------------------------------------------- initial state
def initial_state(cfg):
    from tisph.scene import InitialState
    lo, hi, n_side = geometry(cfg)
    dx = (hi[0] - lo[0]) / n_side
    ax = lo[0] + (np.arange(n_side) + 0.5) * dx
    xx, yy = np.meshgrid(ax, ax, indexing="ij")
    x = np.stack([xx.ravel(), yy.ravel()], axis=1)
    low = low_region(cfg, x)
    rho = np.where(low, LOW[0], HIGH[0])
    p = np.where(low, LOW[2], HIGH[2])
    n = len(x)
    return InitialState(x=x, v=np.zeros((n, 2)), m=rho * dx * dx, rho=rho, p=p,
                        h=np.full(n, cfg.options["h_factor"] * dx))


def low_region(cfg, x):
    if cfg.options["geometry"] == "quarter":
        return x[:, 0] + x[:, 1] < 0.15
    return np.abs(x[:, 0] - 0.3) + np.abs(x[:, 1] - 0.3) < 0.15


# ---------------------------------------------------------------- analysis
def mirror_partner(n_all):
    """partner[k] = the scene index of the mirror image across x = y of the particle with scene index k.
    initial_state lays out an n x n lattice (the full box's 2n x 2n likewise) with index i n + j at
    (x_i, y_j), and the lattice is x <-> y symmetric, so the partner of i n + j is j n + i."""
    side = int(round(np.sqrt(n_all)))
    if side * side != n_all:
        raise ValueError(f"{n_all} particles are not an n x n lattice: no mirror partners by index")
    k = np.arange(n_all)
    return (k % side) * side + k // side


def symmetry_error(state):
    """problems.md §4: max_i |q_i - q(mirror of i across x = y)| / max|q|, the larger over p and rho.

    Mirror partners are matched by identity (the scene index `ident` every particle carries), not by
    position, so the metric holds when particles meet and in f32."""
    from tisph.analysis.metrics import symmetry_error as sym
    ident = np.asarray(state["ident"]).astype(np.int64).ravel()
    n_all = len(ident)
    if not np.array_equal(np.sort(ident), np.arange(n_all)):
        raise ValueError("the particles' scene indices are not 0..N-1: no mirror partners by index")
    order = np.empty_like(ident)
    order[ident] = np.arange(n_all)                # order[k] = the row of the particle with scene index k
    partner = order[mirror_partner(n_all)[ident]]  # row r -> the row of its mirror partner
    return max(sym(state["x"], state["p"], partner=partner), sym(state["x"], state["rho"], partner=partner))


def on_diagonal(cfg, x):
    """(mask, s): the particles of the lattice diagonal x = y, |x - y| < dx/2, and their distance s from the
    corner (quarter box) or from the centre (full box) along it. They stay on it bit for bit by the mirror
    symmetry. The rows beside it start at |x - y| = dx exactly, so a band |x - y| < dx would take them in or
    leave them out by round-off and by the flow (84-128 particles in 0.05 < s < 0.25 at n = 121 depending on
    the method, against the diagonal's 48; docs/second_order.md S15)."""
    lo, hi, n_side = geometry(cfg)
    x = np.asarray(x, float)
    dx = (hi[0] - lo[0]) / n_side
    on = np.abs(x[:, 0] - x[:, 1]) < 0.5 * dx
    if cfg.options["geometry"] == "quarter":
        s = x[on].sum(axis=1) / np.sqrt(2.0)
    else:
        s = np.abs(x[on].sum(axis=1) - 0.6) / np.sqrt(2.0)
    return on, s


def diagonal_solver(cfg):
    """The planar Riemann problem of the initial jump along the diagonal (ExactRiemann), in the mirrored
    coordinate -s: left = the high state, moving towards -s, the diaphragm at -s0, s0 = 0.15/sqrt(2). Negate
    its wave positions and velocities for s. The one place that states the diagonal's problem: exact_diagonal,
    the bench, benchmarks/error_regions.py and the exact-motion floor read it."""
    from tisph.analysis.exact_riemann import ExactRiemann
    return ExactRiemann(HIGH, LOW, cfg.gamma, x0=-0.15 / np.sqrt(2.0))


def exact_diagonal(cfg, s, t):
    """Before the shock reaches the corner, the flow along the diagonal is the planar Riemann problem of
    the initial jump (diagonal_solver). s = distance from the corner (quarter box) or from the centre (full
    box) along the diagonal; returns (rho, v along +s, p). High state at s > s0 = 0.15/sqrt(2)."""
    rho, v, p = diagonal_solver(cfg).sample(-np.asarray(s), t)
    return rho, -v, p
