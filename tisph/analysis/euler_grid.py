"""A finite-volume reference for 2D flows in a walled square box: the Euler equations on a grid (pure NumPy).

MUSCL-Hancock in primitive variables with van Leer slopes and the HLLC flux (Toro, "Riemann Solvers and
Numerical Methods for Fluid Dynamics", 3rd ed., Springer 2009, §10.4 and §14.4), unsplit, with
dt = 0.5 dx / max(|u| + |v| + 2c) and two layers of ghost cells that mirror the four walls. It is not one of
tisph's methods: it gives SPH runs an independent reference where no exact solution exists, such as the
implosion's whole quarter box (benchmarks/implosion_grid_reference.py, docs/second_order.md S15). It conserves
mass to round-off; tests/test_grid_reference.py checks it against the exact planar Riemann problem along the
implosion's diagonal.
"""
import numpy as np


def prim(U, gamma):
    """(rho, u, v, p) from the conserved (rho, rho u, rho v, E), arrays (4, nx, ny)."""
    rho = U[0]
    u, v = U[1] / rho, U[2] / rho
    p = (gamma - 1) * (U[3] - 0.5 * rho * (u * u + v * v))
    return np.array([rho, u, v, p])


def cons(W, gamma):
    """The conserved variables from (rho, u, v, p)."""
    rho, u, v, p = W
    return np.array([rho, rho * u, rho * v, p / (gamma - 1) + 0.5 * rho * (u * u + v * v)])


def reflect(W, ng=2):
    """The ng ghost layers of the primitive state W: walls on all four sides mirror the cells and flip the
    normal velocity."""
    W[:, :ng, :] = W[:, 2 * ng - 1:ng - 1:-1, :]
    W[:, -ng:, :] = W[:, -ng - 1:-2 * ng - 1:-1, :]
    W[1, :ng, :] *= -1
    W[1, -ng:, :] *= -1
    W[:, :, :ng] = W[:, :, 2 * ng - 1:ng - 1:-1]
    W[:, :, -ng:] = W[:, :, -ng - 1:-2 * ng - 1:-1]
    W[2, :, :ng] *= -1
    W[2, :, -ng:] *= -1
    return W


def vanleer(a, b):
    """van Leer's limited slope of the two one-sided differences a, b."""
    return np.where(a * b > 0, 2 * a * b / np.where(a + b == 0, 1, a + b), 0.0)


def hllc(WL, WR, gamma):
    """The HLLC flux (Toro §10.4) across faces normal to x from the primitive states (rho, u normal, v tangential,
    p) on either side."""
    rl, ul, vl, pl = WL
    rr, ur, vr, pr = WR
    cl, cr = np.sqrt(gamma * pl / rl), np.sqrt(gamma * pr / rr)
    sl = np.minimum(ul - cl, ur - cr)
    sr = np.maximum(ul + cl, ur + cr)
    el = pl / (gamma - 1) + 0.5 * rl * (ul * ul + vl * vl)
    er = pr / (gamma - 1) + 0.5 * rr * (ur * ur + vr * vr)
    ss = (pr - pl + rl * ul * (sl - ul) - rr * ur * (sr - ur)) / (rl * (sl - ul) - rr * (sr - ur))
    FL = np.array([rl * ul, rl * ul * ul + pl, rl * ul * vl, (el + pl) * ul])
    FR = np.array([rr * ur, rr * ur * ur + pr, rr * ur * vr, (er + pr) * ur])
    UL = np.array([rl, rl * ul, rl * vl, el])
    UR = np.array([rr, rr * ur, rr * vr, er])

    def star(r, u, v, p, e, s):
        f = r * (s - u) / (s - ss)
        return np.array([f, f * ss, f * v, f * (e / r + (ss - u) * (ss + p / (r * (s - u))))])
    USL, USR = star(rl, ul, vl, pl, el, sl), star(rr, ur, vr, pr, er, sr)
    F = np.where(sl >= 0, FL, np.where(ss >= 0, FL + sl * (USL - UL), np.where(sr > 0, FR + sr * (USR - UR), FR)))
    return F


def step(U, dx, dt, gamma, ng=2):
    """One MUSCL-Hancock step of the interior cells: limited slopes, the half-step predictor in primitive
    variables (both directions), face states, HLLC fluxes, the conservative update."""
    W = reflect(prim(U, gamma), ng)
    dWx = vanleer(W[:, 1:-1, :] - W[:, :-2, :], W[:, 2:, :] - W[:, 1:-1, :])  # cells 1..-2 in x
    dWy = vanleer(W[:, :, 1:-1] - W[:, :, :-2], W[:, :, 2:] - W[:, :, 1:-1])
    # restrict to cells 1..-2 in both
    Wc = W[:, 1:-1, 1:-1]
    ax, ay = dWx[:, :, 1:-1], dWy[:, 1:-1, :]
    r, u, v, p = Wc
    k = 0.5 * dt / dx
    half = np.empty_like(Wc)
    half[0] = r - k * (u * ax[0] + r * ax[1]) - k * (v * ay[0] + r * ay[2])
    half[1] = u - k * (u * ax[1] + ax[3] / r) - k * (v * ay[1])
    half[2] = v - k * (u * ax[2]) - k * (v * ay[2] + ay[3] / r)
    half[3] = p - k * (u * ax[3] + gamma * p * ax[1]) - k * (v * ay[3] + gamma * p * ay[2])
    # x faces between cells i and i+1 (of the restricted array)
    WLx = half[:, :-1, :] + 0.5 * ax[:, :-1, :]
    WRx = half[:, 1:, :] - 0.5 * ax[:, 1:, :]
    Fx = hllc(WLx, WRx, gamma)
    WLy = half[:, :, :-1] + 0.5 * ay[:, :, :-1]
    WRy = half[:, :, 1:] - 0.5 * ay[:, :, 1:]
    sw = [0, 2, 1, 3]
    Fy = hllc(WLy[sw], WRy[sw], gamma)[sw]
    # interior cells: restricted index 1..-2 <-> U index ng..-ng (ng = 2)
    U[:, ng:-ng, ng:-ng] -= dt / dx * (Fx[:, 1:, 1:-1] - Fx[:, :-1, 1:-1]) + dt / dx * (Fy[:, 1:-1, 1:] - Fy[:, 1:-1, :-1])
    return U


def run(rho0, p0, length, t_end, gamma, cfl=0.25):
    """The square box [0, length]^2 with reflecting walls, at rest at t = 0 with the cell values rho0, p0 (N x N
    arrays; cell centres (i + 1/2) length / N on both axes), to t = t_end: (cell centres, (rho, u, v, p) of the
    cells as an array (4, N, N), steps)."""
    ng = 2
    n = rho0.shape[0]
    dx = length / n
    xc = (np.arange(n) + 0.5) * dx
    W = np.ones((4, n + 2 * ng, n + 2 * ng))  # the ghost cells: any valid state (reflect() overwrites them)
    W[1:3] = 0.0
    W[0, ng:-ng, ng:-ng] = rho0
    W[3, ng:-ng, ng:-ng] = p0
    U = cons(W, gamma)
    t, steps = 0.0, 0
    while t < t_end - 1e-14:
        Wi = prim(U, gamma)[:, ng:-ng, ng:-ng]
        c = np.sqrt(gamma * Wi[3] / Wi[0])
        dt = min(2 * cfl * dx / np.max(np.abs(Wi[1]) + np.abs(Wi[2]) + 2 * c), t_end - t)
        U = step(U, dx, dt, gamma, ng)
        t += dt
        steps += 1
    return xc, prim(U, gamma)[:, ng:-ng, ng:-ng], steps


def initial_cells(state, lo, hi):
    """(rho0, p0) as N x N cell arrays from a scene's initial state on the cell-centred square lattice of the box
    [lo, hi]^2, at rest (tisph.lattice.cell_centred's order, x-major: particle i N + j at cell (i, j)), so that the
    grid starts from the scene's own state. Raises ValueError for any other initial state."""
    x = np.asarray(state.x, float)
    n = int(round(np.sqrt(len(x))))
    xc = lo + (np.arange(n) + 0.5) * ((hi - lo) / n)
    X, Y = np.meshgrid(xc, xc, indexing="ij")
    if n * n != len(x) or not np.allclose(x, np.stack([X.ravel(), Y.ravel()], 1), rtol=0, atol=1e-12 * (hi - lo)) \
            or state.p is None:
        raise ValueError("the grid reference needs an initial state (rho, p) on a cell-centred square lattice")
    if np.any(np.asarray(state.v) != 0):
        raise ValueError("the grid reference needs an initial state at rest")
    return np.asarray(state.rho, float).reshape(n, n), np.asarray(state.p, float).reshape(n, n)


def implosion_grid(cells, t):
    """scenes/implosion.py's quarter box at t = 0 (its lattice for n = cells; the scene makes n odd) on as many
    cells, run to time t: (cell centres, (rho, u, v, p), steps)."""
    from ..scene import SCENES_DIR, load_scene
    sc = load_scene(SCENES_DIR / "implosion.py")
    cfg = sc.resolve([("n", cells)])
    lo, hi = cfg.box_lo[0], cfg.box_hi[0]
    rho0, p0 = initial_cells(sc.initial_state(cfg), lo, hi)
    return run(rho0, p0, hi - lo, t, cfg.gamma)


def cached_grid(cells, t, cache=None):
    """implosion_grid(cells, t), read from the .npz file `cache` if it holds this grid (cells, t), else computed
    and, with `cache` given, written there (the 801^2 grid to t = 0.05 takes about 9 minutes here)."""
    if cache:
        try:
            with np.load(cache) as d:
                if int(d["cells"]) == cells and float(d["t"]) == t:
                    return d["xc"], d["W"], int(d["steps"])
        except FileNotFoundError:
            pass
    xc, W, steps = implosion_grid(cells, t)
    if cache:
        np.savez(cache, xc=xc, W=W, steps=steps, cells=cells, t=t)
    return xc, W, steps


def sample(xc, q, x):
    """Bilinear interpolation of the cell-centred field q (cells x cells, centres xc on both axes) at the points
    x (N, 2); between the outermost centres and the walls the nearest centre's value."""
    dx = xc[1] - xc[0]
    f = np.clip((x - xc[0]) / dx, 0.0, len(xc) - 1.0 - 1e-12)
    i = np.floor(f).astype(int)
    w = f - i
    i1 = np.minimum(i + 1, len(xc) - 1)
    return ((1 - w[:, 0]) * ((1 - w[:, 1]) * q[i[:, 0], i[:, 1]] + w[:, 1] * q[i[:, 0], i1[:, 1]])
            + w[:, 0] * ((1 - w[:, 1]) * q[i1[:, 0], i[:, 1]] + w[:, 1] * q[i1[:, 0], i1[:, 1]]))


def _zone_means(e, st, wall_band):
    """(particle mean, volume-weighted mean, mean within wall_band of the walls x = 0 and y = 0, mean elsewhere)
    of the per-particle errors e."""
    x = st["x"]
    vol = st["m"] / st["rho"]
    wall = (x[:, 0] < wall_band) | (x[:, 1] < wall_band)
    return float(e.mean()), float(np.sum(e * vol) / vol.sum()), float(e[wall].mean()), float(e[~wall].mean())


def box_l1(xc, rho_grid, st, wall_band=0.02):
    """L1(rho) of the particles against the grid over the whole quarter box: (particle mean, volume-weighted
    mean, mean within wall_band of the walls x = 0 and y = 0, mean elsewhere)."""
    return _zone_means(np.abs(st["rho"] - sample(xc, rho_grid, st["x"])), st, wall_band)


def box_errors(xc, W, st, wall_band=0.02):
    """The particles' L1 errors against the grid's (rho, u, v, p) W over the whole quarter box, for rho, p and the
    velocity (|v - v_grid|, the Euclidean norm of the difference): {name: box_l1's four means}."""
    x = st["x"]
    errs = {"rho": np.abs(st["rho"] - sample(xc, W[0], x)),
            "p": np.abs(st["p"] - sample(xc, W[3], x)),
            "v": np.hypot(st["v"][:, 0] - sample(xc, W[1], x), st["v"][:, 1] - sample(xc, W[2], x))}
    return {k: _zone_means(e, st, wall_band) for k, e in errs.items()}


def low_gas_extent(xc, rho, level=0.6):
    """How far gas below `level` reaches from the corner (0, 0) of a cell field rho (cells x cells, centres xc on both
    axes): (along the diagonal, the distance s = sqrt(2) x of the farthest diagonal cell with rho < level; along
    the wall x = 0, the centre y of the farthest cell of the first column with rho < level; the lowest rho; 0 for
    a line with no such cell). In the implosion at t = 2.5 (low gas rho ~ 0.4 in a corner of rho ~ 0.8) Liska &
    Wendroff's (2003, SIAM J. Sci. Comput. 25, 995, §4.7) jet is a finger of low gas along the diagonal whose
    head runs ahead of the rest, so a diagonal extent well beyond the wall's marks it; a quarter disc gives a
    ratio near 1."""
    s = np.sqrt(2.0) * xc

    def farthest(line, at):
        below = np.nonzero(line < level)[0]
        return float(at[below[-1]]) if len(below) else 0.0
    return farthest(np.diag(rho), s), farthest(rho[0, :], xc), float(rho.min())
