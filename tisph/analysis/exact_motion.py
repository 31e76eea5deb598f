"""The density estimates of SPH for particles that move exactly with a planar flow: the representation floor.

An SPH run's density error has two parts: how far its particles are from where the flow carries the fluid (the
dynamics: dissipation, the start-up of a sharp initial jump, noise), and what the density estimate makes of
particles that are exactly where they should be (the representation: eq. (1) smooths a density jump over the
kernel, a lattice stretched by the flow sums a little off). This module gives the second part for a flow with
an exact solution that is planar along a direction n (a Riemann problem, such as the implosion's diagonal
before the shock reaches the corner): each particle keeps its transverse position and moves along n by the
exact flow map, and the density sums are evaluated there with the particles' own masses (docs/second_order.md
S17). It is NumPy, for a few hundred target particles; it is not part of a run.
"""
import numpy as np


def planar_flow_map(S, rho0, rho_t, hi, lo=0.0, samples=400001):
    """Positions s at time t of the fluid elements that were at S at t = 0, for a planar flow with density
    rho0(s) at t = 0 and rho_t(s) at t (callables on arrays) on lo <= s <= hi, whose point hi has not moved
    (the flow is undisturbed there). Mass conservation along the flow:

        integral_s^hi rho_t ds' = integral_S^hi rho0 dS'

    both sides by the trapezoidal rule on `samples` points (a jump costs at most half a sample's mass: with
    the default 4e5 samples over the implosion's diagonal, s is off by ~1e-6, against a spacing of 2.5e-3 at
    n = 121). Elements whose mass from hi exceeds the whole [lo, hi] at time t raise ValueError."""
    g = np.linspace(lo, hi, samples)

    def mass_above(rho):
        r = np.asarray(rho(g), float)
        c = np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(g))])
        return c[-1] - c  # decreasing from the whole mass at lo to 0 at hi
    m0, mt = mass_above(rho0), mass_above(rho_t)
    mS = np.interp(np.asarray(S, float), g, m0)
    if np.any(mS > mt[0] * (1 + 1e-12)):
        raise ValueError("an element's mass from hi exceeds [lo, hi] at time t: lower lo")
    return np.interp(mS, mt[::-1], g[::-1])


def _bracket(kernel, q2):
    """W h^d / sigma of tisph/physics/kernels.py's Gaussians, in NumPy: `gaussian` (the paper's eq. 4,
    exp(-q^2) truncated at q = 3) and `gaussian-tc` (exp(-q^2) - e^-9 (10 - q^2), C^1 at q = 3; its W is what
    its density sum uses, the held gradient does not enter)."""
    if kernel == "gaussian":
        return np.where(q2 < 9.0, np.exp(-q2), 0.0)
    if kernel == "gaussian-tc":
        e9 = np.exp(-9.0)
        return np.where(q2 < 9.0, np.exp(-q2) - e9 * (10.0 - q2), 0.0)
    raise ValueError(f"kernel {kernel!r}: the exact-motion sums know gaussian and gaussian-tc")


def kernel_sum(x, weight, h, targets, kernel="gaussian-tc", chunk=64):
    """sum_j weight_j W(|x_i - x_j|, h) for each index i in `targets`, with one constant h and the kernel
    `kernel` (its normalisation sigma from tisph/physics/kernels.py; constructing a kernel starts no Taichi
    runtime). x is (N, d)."""
    from ..physics.kernels import make_kernel
    x = np.asarray(x, float)
    d = x.shape[1]
    sigma = make_kernel(kernel, d).sigma
    weight = np.asarray(weight, float)
    targets = np.asarray(targets)
    out = np.empty(len(targets))
    for a in range(0, len(targets), chunk):
        t = targets[a:a + chunk]
        q2 = ((x[None, :, :] - x[t, None, :]) ** 2).sum(axis=2) / (h * h)
        out[a:a + chunk] = (_bracket(kernel, q2) * weight[None, :]).sum(axis=1) * sigma * h ** (-d)
    return out


def density_floors(X, m, h, normal, S_to_s, exact, targets, gamma, kernel="gaussian-tc"):
    """The two density estimates for the lattice X (N, d) with masses m, moved along the unit `normal` by the
    flow map S -> S_to_s(S) (S = X . normal), at the particles `targets`:

        mass   (eq. 1)            rho_i = sum_j m_j W_ij
        energy (physics/density)  rho_i = sum_j m_j u_j W_ij / u_i

    with u = p / ((gamma - 1) rho) of the exact solution at each moved particle. exact(s) -> (rho, v, p) along
    n; `kernel` as kernel_sum's. Returns (s of the targets, exact rho there, rho mass, rho energy)."""
    X = np.asarray(X, float)
    normal = np.asarray(normal, float)
    S = X @ normal
    s = S_to_s(S)
    x = X + (s - S)[:, None] * normal[None, :]
    rho_e, _, p_e = exact(s)
    u = p_e / ((gamma - 1.0) * rho_e)
    rho_mass = kernel_sum(x, m, h, targets, kernel)
    rho_energy = kernel_sum(x, np.asarray(m) * u, h, targets, kernel) / u[targets]
    return s[targets], rho_e[targets], rho_mass, rho_energy


def riemann_floors(X, m, h, normal, s0, rho_below, rho_above, exact, targets, gamma, hi, lo=0.0,
                   kernel="gaussian-tc"):
    """density_floors for a planar Riemann problem: the initial density jumps at S = s0 along `normal` from
    rho_below to rho_above; exact(s) -> (rho, v, p) at the time asked; [lo, hi] covers the lattice along
    `normal` and the flow is undisturbed at hi."""
    def flow(S):
        return planar_flow_map(S, lambda q: np.where(q < s0, rho_below, rho_above), lambda q: exact(q)[0],
                               hi, lo)
    return density_floors(X, m, h, normal, flow, exact, targets, gamma, kernel)


def implosion_floors(n, t=0.05):
    """riemann_floors for scenes/implosion.py's quarter box at n (its lattice, masses, h and kernel), at the
    particles of its lattice diagonal (the on_diagonal hook), against its exact_diagonal at time t (before the
    shock reaches the corner, t <= 0.05). The jump's two densities are the diagonal_solver hook's states. Returns density_floors' (s, exact rho, rho mass, rho energy)."""
    from ..scene import SCENES_DIR, load_scene
    sc = load_scene(SCENES_DIR / "implosion.py")
    cfg = sc.resolve([("n", n)])
    init = sc.initial_state(cfg)
    X, m = np.asarray(init.x, float), np.asarray(init.m, float)
    ex = sc.hook("diagonal_solver", "the exact-motion floor")(cfg)
    rho_high, rho_low = ex.left[0], ex.right[0]
    on = np.flatnonzero(sc.hook("on_diagonal", "the exact-motion floor")(cfg, X)[0])
    diagonal = sc.hook("exact_diagonal", "the exact-motion floor")
    # the diaphragm x + y = 0.15 at s0 = 0.15/sqrt 2; the far corner, s = sqrt 2 x the side, is at rest
    return riemann_floors(X, m, float(init.h[0]), np.ones(2) / np.sqrt(2.0), 0.15 / np.sqrt(2.0), rho_low, rho_high,
                          lambda s: diagonal(cfg, s, t), on, cfg.gamma, np.sqrt(2.0) * (cfg.box_hi[0] - cfg.box_lo[0]),
                          kernel=cfg.kernel)
