"""Second-order pair states: linear reconstruction to the pair midpoint with a van Leer pair limiter
(docs/second_order.md S2; Rosswog 2020, MNRAS 498, 4230, "MAGMA2", eqs. 17-20; Frontiere et al. 2017).

For a pair (i, j) with x_ij = x_i - x_j and a quantity q with particle gradients, the slopes projected on the
line of centres are s_i = grad q_i . x_ij and s_j = grad q_j . x_ij; the midpoint values seen from each side

    q_i^R = q_i - Phi s_i / 2,      q_j^L = q_j + Phi s_j / 2

with the van Leer limiter Phi = max(0, min(1, 4 A / (1 + A)^2)), A = s_i / s_j, which equals
4 s_i s_j / (s_i + s_j)^2 when the slopes agree in sign and 0 otherwise (it never exceeds 1). Phi is symmetric
in i and j, and the values are clipped into the pair's range (or each into its own half of it, so that they
cannot cross: `ordered_midpoint_states`), a symmetric bound, so a step between two particles never
overshoots either state: swapping i and j swaps q^R and q^L exactly, which keeps the pair terms
antisymmetric and momentum and energy conserved to round-off.
"""
import taichi as ti

from ..backend import is_f64


@ti.func
def van_leer(s_i, s_j):
    """Pair limiter Phi(s_i, s_j) in [0, 1] (S2): 1 for equal slopes, 0 for slopes of opposite sign or zero."""
    prod = s_i * s_j
    den = s_i + s_j
    ok = prod > 0.0
    return ti.select(ok, 4.0 * prod / ti.select(ok, den * den, 1.0), 0.0)


@ti.func
def van_leer3(a_i, a_j, b_i, b_j, c_i, c_j):
    """van_leer of three slope pairs with one division instead of three (divisions dominate the pair loop,
    docs/performance.md §4): Phi_k = 4 s_i s_j / t_k, t_k = (s_i + s_j)^2, from 1/(t_a t_b t_c). Each t_k is
    floored at 1e-30, which can only lower Phi_k where both slopes are negligible (|s| < 1e-15), so
    0 <= Phi_k <= 1 still holds and the product stays far inside the f64 range. In f32 the product could leave
    the range, so f32 keeps three divisions."""
    pa, pb, pc = ti.max(a_i * a_j, 0.0), ti.max(b_i * b_j, 0.0), ti.max(c_i * c_j, 0.0)
    ra, rb, rc = 0.0, 0.0, 0.0
    if ti.static(is_f64()):
        ta = ti.max((a_i + a_j) * (a_i + a_j), 1e-30)
        tb = ti.max((b_i + b_j) * (b_i + b_j), 1e-30)
        tc = ti.max((c_i + c_j) * (c_i + c_j), 1e-30)
        inv = 4.0 / (ta * tb * tc)
        ra, rb, rc = pa * inv * tb * tc, pb * inv * ta * tc, pc * inv * ta * tb
    else:
        ra, rb, rc = van_leer(a_i, a_j), van_leer(b_i, b_j), van_leer(c_i, c_j)
    return ra, rb, rc


@ti.func
def midpoint_states(q_i, q_j, s_i, s_j, phi):
    """(q_i^R, q_j^L): the limited linear reconstructions of q to the pair midpoint (S2), clipped to the
    pair's range. The two values may cross (a smooth field with curvature): used for the normal velocity and
    the density, where a crossed jump only switches p*_b off or changes Z slightly."""
    lo = ti.min(q_i, q_j)
    hi = ti.max(q_i, q_j)
    return (ti.min(ti.max(q_i - 0.5 * phi * s_i, lo), hi), ti.min(ti.max(q_j + 0.5 * phi * s_j, lo), hi))


@ti.func
def ordered_midpoint_states(q_i, q_j, s_i, s_j, phi):
    """midpoint_states clipped to each side's own half of the pair's range, [q_i, mean] and [q_j, mean] with
    mean = (q_i + q_j)/2, so that the reconstructed jump q_i^R - q_j^L keeps the sign of q_i - q_j and is no
    larger: the two values may meet (a linear field: both equal the mean) but never cross. Used for the
    pressure jump of u*, the conduction-like term (p_i - p_j)/(Z_i + Z_j): where both slopes are steeper than
    the pair's own difference (a particle just ahead of a strong shock, whose gradient sees the shocked gas),
    a crossed jump reversed u* and the Riemann solution cooled the cold particle below u = 0 (the Noh problem
    at t = 0.596 with the whole-range bound)."""
    mean = 0.5 * (q_i + q_j)
    qr = ti.min(ti.max(q_i - 0.5 * phi * s_i, ti.min(q_i, mean)), ti.max(q_i, mean))
    ql = ti.min(ti.max(q_j + 0.5 * phi * s_j, ti.min(q_j, mean)), ti.max(q_j, mean))
    return qr, ql


@ti.func
def close_pair_factor(r, inv_spacing):
    """The close-pair switch (S2, after MAGMA2): 1 for r >= the local mean spacing s, and for r < s
    (1 - (x / 0.52)^2)^4 with x = 1 - r/s, 0 beyond x = 0.52. Multiplies Phi, so pairs closer than the mean
    particle spacing get the full first-order dissipation (damps particle noise and pairing).

    MAGMA2 uses exp(-((r - s) / (0.2 hbar))^2); at hbar = 1.3 s (the lattice) that is exp(-(x / 0.26)^2),
    which (1 - y^2/4)^4, y = x / 0.26, follows to within 0.08. The polynomial on 1/s (stored per particle)
    needs no division and no exp in the pair loop (docs/performance.md §4)."""
    x = 1.0 - r * inv_spacing
    t = ti.max(1.0 - x * x * 3.698224852071006, 0.0)  # 1 / 0.52^2
    t2 = t * t
    return ti.select(x > 0.0, t2 * t2, 1.0)

