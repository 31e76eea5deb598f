"""Gresho-Chan vortex, 2D, walled box: a stationary smooth flow, the order-of-accuracy test (problems.md §5).

Box [-0.5, 0.5]^2 with mirror walls on all four sides (the gas is at rest for r >= 0.4, so the walls agree with
the exact solution), rho = 1, gamma = 5/3, v = v_phi(r) (-y, x)/r with the pressure that balances the
centrifugal force, dp/dr = rho v_phi^2 / r (Gresho & Chan 1990):

    r < 0.2:          v_phi = 5 r       p = 5 + 12.5 r^2
    0.2 <= r < 0.4:   v_phi = 2 - 5 r   p = 9 + 12.5 r^2 - 20 r + 4 ln(5 r)
    r >= 0.4:         v_phi = 0         p = 3 + 4 ln 2

Cell-centred square lattice of n x n particles (tisph.lattice.cell_centred, spacing dx = 1/n; symmetrised so
that -x of every particle is a particle bit for bit, whatever n), equal masses
rho dx^2, constant h = h_factor dx, Gaussian kernel (as the implosion). The lattice is invariant under the
quarter turn (x, y) -> (-y, x), and so is the vortex: `symmetry_error` measures that defect. The exact
solution is the initial state at every time; `error_norms` gives L1(v_phi) against it (the inner ring turns
once by t = 1.26, so t = 1 is most of a turn).
    python -m tisph scenes/gresho.py                      # n = 64, classic and riemann, to t = 1
Order study (n = 32 ... 256):  python -m tisph.studies.gresho_order
At h = 1.3 dx the particle noise of the sheared lattice caps riemann-muscl-cg's order near 1 (0.97 over 64-256);
with 1.5x the neighbours (--set h_factor=1.6) every method's order rises, its own to 1.08 (second_order.md S14).
"""
import numpy as np

from tisph.config import SimConfig

# ---------------------------------------------------------------- configuration
CONFIG = SimConfig(
    dim=2, box_lo=(-0.5, -0.5), box_hi=(0.5, 0.5), walls=(True, True), gamma=5.0 / 3.0,
    method="riemann", methods=("classic", "riemann", "riemann-muscl", "riemann-muscl-cg"), kernel="gaussian",
    h_mode="constant", n=64, t_end=1.0, frames=10, cfl=0.3,
    options=dict(
        h_factor=1.3,        # h = h_factor * dx (constant)
        p_range="4.9,5.8",   # colour limits of pressure frames (p runs from 5 at the centre to 3 + 4 ln 2)
        rho_range="0.9,1.1",  # colour limits of density frames
        res=256,             # frame resolution in pixels per side
    ),
)
R_CORE, R_RING = 0.2, 0.4      # the two kinks of the velocity profile
KINK_BAND = 0.05               # half-width of the bands around the kinks in error_norms' split of L1(v_phi)
P_OUTER = 3.0 + 4.0 * np.log(2.0)


# ---------------------------------------------------------------- exact solution
def v_phi(r):
    """Exact azimuthal velocity at radius r (array)."""
    r = np.asarray(r, float)
    return np.where(r < R_CORE, 5.0 * r, np.where(r < R_RING, 2.0 - 5.0 * r, 0.0))


def pressure(r):
    """Exact pressure at radius r: p(0) = 5 plus the integral of rho v_phi^2 / r (continuous at 0.2, 0.4)."""
    r = np.asarray(r, float)
    ring = 9.0 + 12.5 * r * r - 20.0 * r + 4.0 * np.log(5.0 * np.clip(r, R_CORE, R_RING))
    return np.where(r < R_CORE, 5.0 + 12.5 * r * r, np.where(r < R_RING, ring, P_OUTER))


def polar(x, v):
    """(r, v_phi, v_r) of particles at positions x (N, 2) with velocities v (N, 2); v_phi = v_r = 0 at r = 0."""
    r = np.hypot(x[:, 0], x[:, 1])
    safe = np.where(r > 0, r, 1.0)
    vphi = np.where(r > 0, (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]) / safe, 0.0)
    vr = np.where(r > 0, (x[:, 0] * v[:, 0] + x[:, 1] * v[:, 1]) / safe, 0.0)
    return r, vphi, vr


# ---------------------------------------------------------------- initial state
def initial_state(cfg):
    from tisph.lattice import cell_centred
    from tisph.scene import InitialState
    x, spacing = cell_centred(cfg.box_lo, cfg.box_hi, (cfg.n, cfg.n))
    x = 0.5 * (x - x[::-1])  # exactly symmetric about 0 (particle N-1-i at -x_i), not only to round-off
    dx = float(spacing[0])
    r = np.hypot(x[:, 0], x[:, 1])
    safe = np.where(r > 0, r, 1.0)
    speed = np.where(r > 0, v_phi(r) / safe, 0.0)
    v = np.stack([-x[:, 1] * speed, x[:, 0] * speed], axis=1)
    n = len(x)
    rho = np.ones(n)
    return InitialState(x=x, v=v, m=rho * dx * dx, rho=rho, p=pressure(r),
                        h=np.full(n, cfg.options["h_factor"] * dx))


# ---------------------------------------------------------------- analysis
def error_norms(cfg, state):
    """Errors of `state` (particles in scene order, at any time: the vortex is stationary) against the exact
    solution, over the particles with r_i < 0.5 at their current positions (the inscribed disc):

      L1_vphi    = mean_i |v_phi,i - v_phi(r_i)|         (problems.md §5: a plain particle mean; the masses are
                                                          equal, so it is also the mass-weighted mean)
      L1_vr      = mean_i |v_r,i|                        (the exact radial velocity is 0)
      Linf_vphi  = max_i |v_phi,i - v_phi(r_i)|
      L1_p       = mean_i |p_i - p(r_i)|                 (p from the summation density and u)
      L1_vphi_kinks, L1_vphi_smooth                      L1_vphi split in two shares that add up to it: the
                 particles within KINK_BAND of a kink of v_phi (r = 0.2, 0.4: the slope jumps there, and a
                 linear reconstruction is first order whatever its limiter) and the others (where the profile
                 is smooth); the bands are fixed in r, the same at every n, so each share has its own order
      L1_vphi_mean, L1_vphi_scatter                      the error e_i = v_phi,i - v_phi(r_i) split by radius:
                 with e_b the mean of e over the ring b of width dx = 1/n that holds particle i, the mean of
                 |e_b| (the error of the azimuthally averaged profile) and of |e_i - e_b| (the particle noise
                 about it); each is at most L1_vphi + the other
    v_phi,i = (x_i v_y,i - y_i v_x,i) / r_i, v_r,i = (x_i . v_i) / r_i (both 0 for a particle at r = 0)."""
    x, v = np.asarray(state["x"], float), np.asarray(state["v"], float)
    r, vphi, vr = polar(x, v)
    disc = r < 0.5
    e = (vphi - v_phi(r))[disc]
    err = np.abs(e)
    out = dict(L1_vphi=float(err.mean()), L1_vr=float(np.abs(vr[disc]).mean()), Linf_vphi=float(err.max()))
    rd = r[disc]
    kink = (np.abs(rd - R_CORE) < KINK_BAND) | (np.abs(rd - R_RING) < KINK_BAND)
    out.update(L1_vphi_kinks=float(err[kink].sum() / err.size), L1_vphi_smooth=float(err[~kink].sum() / err.size))
    ring = np.floor(rd * cfg.n).astype(int)  # rings of width dx = 1/n (the box is 1 wide)
    e_ring = (np.bincount(ring, e) / np.maximum(np.bincount(ring), 1))[ring]
    out.update(L1_vphi_mean=float(np.abs(e_ring).mean()), L1_vphi_scatter=float(np.abs(e - e_ring).mean()))
    if "p" in state:
        out["L1_p"] = float(np.abs(np.asarray(state["p"], float) - pressure(r))[disc].mean())
    return out


def quarter_turn_partner(n_side):
    """partner[i]: the lattice index of the image of particle i under (x, y) -> (-y, x). Particle i = a n + b
    sits at (x_a, y_b) (C order of cell_centred); its image is (x_(n-1-b), y_a)."""
    a, b = np.divmod(np.arange(n_side * n_side), n_side)
    return (n_side - 1 - b) * n_side + a


def symmetry_error(state):
    """Quarter-turn defect: max over q = p, rho of max_i |q_i - q_partner(i)| / max|q|, and for the velocity
    max_i |v_partner(i) - R v_i| / max|v| with R the quarter turn; partners fixed by the initial lattice (the
    state is in scene order)."""
    n_side = int(round(np.sqrt(len(state["m"]))))
    partner = quarter_turn_partner(n_side)
    err = [float(np.abs(state[q] - state[q][partner]).max() / np.abs(state[q]).max()) for q in ("p", "rho")]
    v = np.asarray(state["v"], float)
    turned = np.stack([-v[:, 1], v[:, 0]], axis=1)
    vmax = np.abs(v).max()
    err.append(float(np.abs(v[partner] - turned).max() / vmax) if vmax > 0 else 0.0)
    return max(err)
