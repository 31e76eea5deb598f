"""A grid reference for the implosion's first instants: 2D Euler on the quarter box by a finite-volume scheme.

    python benchmarks/implosion_grid_reference.py --cells 400 --t 0.04 --sph riemann:121 riemann-muscl:121
    python benchmarks/implosion_grid_reference.py --box --cells 800 --t 0.05 --sph classic:121 riemann-muscl:121 \
        riemann-muscl:121:density=energy        # whole-box L1(rho) against the grid

The quarter box [0, 0.3]^2 of scenes/implosion.py (rho = 0.125, p = 0.14 where x + y < 0.15, rho = p = 1 elsewhere,
gamma = 1.4, reflecting walls) on a grid of cells x cells, MUSCL-Hancock in primitive variables with van Leer
slopes, the HLLC flux (Toro, "Riemann Solvers and Numerical Methods for Fluid Dynamics", 3rd ed., §10.4 and
§14.4), unsplit, dt = 0.5 dx / max(|u| + |v| + 2c), ghost cells mirroring the walls. A check, not a solver of the
project: it conserves mass to round-off, and along the diagonal at t = 0.05 with 400^2 cells its L1(rho)
against the exact planar Riemann problem (the scene's exact_diagonal) over 0.05 < s < 0.25 is 0.0023.

It prints the lowest v_y (the flow along the wall x = 0, towards the corner) in each of the first columns of
cells, and the same for the first layers of particles of each SPH run named by --sph (method:n; float sums):
the oblique incident shock meets the wall in a Mach reflection, whose stem drives a thin jet along the wall
(docs/second_order.md S15).
"""
import argparse

import numpy as np


G = 1.4


def prim(U):
    """(rho, u, v, p) from the conserved (rho, rho u, rho v, E), arrays (4, nx, ny)."""
    rho = U[0]
    u, v = U[1] / rho, U[2] / rho
    p = (G - 1) * (U[3] - 0.5 * rho * (u * u + v * v))
    return np.array([rho, u, v, p])


def cons(W):
    """The conserved variables from (rho, u, v, p)."""
    rho, u, v, p = W
    return np.array([rho, rho * u, rho * v, p / (G - 1) + 0.5 * rho * (u * u + v * v)])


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


def hllc(WL, WR):
    """x-direction HLLC flux from primitive states (rho, u_normal, v_tangential, p)."""
    rl, ul, vl, pl = WL
    rr, ur, vr, pr = WR
    cl, cr = np.sqrt(G * pl / rl), np.sqrt(G * pr / rr)
    sl = np.minimum(ul - cl, ur - cr)
    sr = np.maximum(ul + cl, ur + cr)
    el = pl / (G - 1) + 0.5 * rl * (ul * ul + vl * vl)
    er = pr / (G - 1) + 0.5 * rr * (ur * ur + vr * vr)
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


def step(U, dx, dt, ng=2):
    """One MUSCL-Hancock step of the interior cells: limited slopes, the half-step predictor in primitive
    variables (both directions), face states, HLLC fluxes, the conservative update."""
    W = reflect(prim(U), ng)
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
    half[3] = p - k * (u * ax[3] + G * p * ax[1]) - k * (v * ay[3] + G * p * ay[2])
    # x faces between cells i and i+1 (of the restricted array)
    WLx = half[:, :-1, :] + 0.5 * ax[:, :-1, :]
    WRx = half[:, 1:, :] - 0.5 * ax[:, 1:, :]
    Fx = hllc(WLx, WRx)
    WLy = half[:, :, :-1] + 0.5 * ay[:, :, :-1]
    WRy = half[:, :, 1:] - 0.5 * ay[:, :, 1:]
    sw = [0, 2, 1, 3]
    Fy = hllc(WLy[sw], WRy[sw])[sw]
    # interior cells: restricted index 1..-2 <-> U index ng..-ng (ng = 2)
    U[:, ng:-ng, ng:-ng] -= dt / dx * (Fx[:, 1:, 1:-1] - Fx[:, :-1, 1:-1]) + dt / dx * (Fy[:, 1:-1, 1:] - Fy[:, 1:-1, :-1])
    return U


def run(N, T, L=0.3, cfl=0.25):
    """The quarter box on N x N cells from t = 0 to T: (cell centres, (rho, u, v, p) of the cells, steps)."""
    ng = 2
    dx = L / N
    xc = (np.arange(N) + 0.5) * dx
    X, Y = np.meshgrid(xc, xc, indexing="ij")
    low = X + Y < 0.15
    W = np.zeros((4, N + 2 * ng, N + 2 * ng))
    W[0, ng:-ng, ng:-ng] = np.where(low, 0.125, 1.0)
    W[3, ng:-ng, ng:-ng] = np.where(low, 0.14, 1.0)
    W[0][W[0] == 0] = 1.0  # the ghost cells: any valid state (reflect() overwrites them each step)
    W[3][W[3] == 0] = 1.0
    U = cons(W)
    t, steps = 0.0, 0
    while t < T - 1e-14:
        Wi = prim(U)[:, ng:-ng, ng:-ng]
        c = np.sqrt(G * Wi[3] / Wi[0])
        dt = 2 * cfl * dx / np.max(np.abs(Wi[1]) + np.abs(Wi[2]) + 2 * c)
        dt = min(dt, T - t)
        U = step(U, dx, dt, ng)
        t += dt
        steps += 1
    Wi = prim(U)[:, ng:-ng, ng:-ng]
    return xc, Wi, steps


def grid_wall_jet(cells, t, columns=6):
    """(steps, [(x, lowest v_y, its y)] for the first `columns` columns of cells at time t)."""
    xc, W, steps = run(cells, t)
    rows = []
    for i in range(columns):
        k = int(np.argmin(W[2][i]))
        rows.append((float(xc[i]), float(W[2][i, k]), float(xc[k])))
    return steps, rows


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


def sph_state(method, n, t, sets=()):
    """(Simulation, state) of the implosion at n run to t with the scene's settings plus `sets` (key, value)."""
    from tisph import backend
    backend.init("cpu", "f64", quiet=True)
    from tisph.core.simulation import Simulation
    from tisph.scene import SCENES_DIR, load_scene
    sc = load_scene(SCENES_DIR / "implosion.py")
    cfg = sc.resolve([("n", n)] + list(sets))
    sim = Simulation(cfg, sc.initial_state(cfg), method=method)
    sim.run(t)
    return sim, sim.state()


def box_l1(xc, rho_grid, st, wall_band=0.02):
    """L1(rho) of the particles against the grid over the whole quarter box: (particle mean, volume-weighted
    mean, mean within wall_band of the walls x = 0 and y = 0, mean elsewhere)."""
    x = st["x"]
    e = np.abs(st["rho"] - sample(xc, rho_grid, x))
    vol = st["m"] / st["rho"]
    wall = (x[:, 0] < wall_band) | (x[:, 1] < wall_band)
    return float(e.mean()), float(np.sum(e * vol) / vol.sum()), float(e[wall].mean()), float(e[~wall].mean())


def sph_wall_jet(method, n, t, layers=4):
    """(steps, [(x, lowest v_y, its y)] for the first `layers` lattice columns of particles, SPH at time t)."""
    from tisph import backend
    backend.init("cpu", "f64", quiet=True)
    from tisph.core.simulation import Simulation
    from tisph.scene import SCENES_DIR, load_scene
    sc = load_scene(SCENES_DIR / "implosion.py")
    cfg = sc.resolve([("n", n), ("sums", "float")])
    sim = Simulation(cfg, sc.initial_state(cfg), method=method)
    sim.run(t)
    st = sim.state()
    x, v, dx = st["x"], st["v"], 0.3 / n
    rows = []
    for layer in range(layers):
        sel = np.abs(x[:, 0] - (layer + 0.5) * dx) < 0.5 * dx
        k = int(np.argmin(v[sel, 1]))
        rows.append(((layer + 0.5) * dx, float(v[sel, 1][k]), float(x[sel, 1][k])))
    return sim.steps, rows


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cells", type=int, nargs="+", default=[400])
    p.add_argument("--t", type=float, default=0.04)
    p.add_argument("--sph", nargs="*", default=[], help="method:n, e.g. riemann-muscl:121")
    p.add_argument("--box", action="store_true", help="instead: whole-box L1(rho) of each --sph run (the scene's "
                   "exact sums; method:n or method:n:key=value,...) against the finest grid, at --t")
    a = p.parse_args(argv)
    if a.box:
        xc, W, steps = run(max(a.cells), a.t)
        print(f"grid {max(a.cells)}^2 to t = {a.t}, {steps} steps")
        for spec in a.sph:
            method, n, *kv = spec.split(":")
            sets = [tuple(item.split("=", 1)) for item in (kv[0].split(",") if kv else [])]
            sim, st = sph_state(method, int(n), a.t, sets)
            l1 = box_l1(xc, W[0], st)
            print(f"{spec}: L1(rho) {l1[0]:.5f} (volume-weighted {l1[1]:.5f}; within 0.02 of the walls x = 0, y = 0 "
                  f"{l1[2]:.5f}, elsewhere {l1[3]:.5f}), {sim.steps} steps")
        return
    for cells in a.cells:
        steps, rows = grid_wall_jet(cells, a.t)
        print(f"grid {cells}^2, {steps} steps: " + "; ".join(f"x = {x:.4f}: {v:.3f} (y = {y:.4f})" for x, v, y in rows))
    for spec in a.sph:
        method, n = spec.split(":")
        steps, rows = sph_wall_jet(method, int(n), a.t)
        print(f"{method} n = {n}, {steps} steps: " + "; ".join(f"x = {x:.4f}: {v:.3f} (y = {y:.4f})" for x, v, y in rows))


if __name__ == "__main__":
    main()
