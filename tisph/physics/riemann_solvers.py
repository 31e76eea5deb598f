"""Pairwise acoustic Riemann solutions (physics.md §4, §5, §7): pure `ti.func`s on the two states along a direction.

Convention: e points from the left state L to the right state R; u_L = v_L.e, u_R = v_R.e; Z = rho c is the
acoustic impedance. The paper's eq. (6) prints the velocity term of p* with the wrong sign and eqs. (9), (11)
print v_j^R where the contact velocity u* is meant; physics.md §4 gives the forms used here.

The pair loops divide once per pair (docs/performance.md §4), so each solver comes in a form that takes
inv_z = 1/(Z_L + Z_R) from the caller (`*_inv`, used by the methods) and a standalone form (tests, reading).
"""
import taichi as ti


@ti.func
def contact_velocity_inv(p_l, u_l, z_l, p_r, u_r, z_r, inv_z):
    """physics.md §4 (paper eq. 7 as corrected): u* = (Z_L u_L + Z_R u_R + p_L - p_R) / (Z_L + Z_R)."""
    return (z_l * u_l + z_r * u_r + p_l - p_r) * inv_z


@ti.func
def acoustic_pressure_inv(p_l, z_l, p_r, z_r, du_lr, inv_z):
    """physics.md §4 (paper eq. 6 corrected): p* = (Z_R p_L + Z_L p_R + Z_L Z_R (u_L - u_R)) / (Z_L + Z_R)."""
    return (z_r * p_l + z_l * p_r + z_l * z_r * du_lr) * inv_z


@ti.func
def two_shock_impedances(z_l, rho_l, z_r, rho_r, dp_lr, du_lr, a):
    """physics.md §4a: the impedances of a two-shock approximation (Dukowicz 1985, J. Comput. Phys. 61, 119), one
    fixed-point step from the acoustic star state. A side that the acoustic contact velocity u* compresses, by
    the particle-velocity jump w = u_L - u* > 0 (left) or u* - u_R > 0 (right), carries a shock whose Lagrangian
    speed in an ideal gas is exactly W = a w + sqrt(c^2 + (a w)^2), a = (gamma + 1)/4 (the Hugoniot), so
        Z = rho a w + sqrt((rho c)^2 + (rho a w)^2);
    a side it expands keeps Z = rho c (acoustic). With dp = p_L - p_R and du = u_L - u_R:
        u_L - u* = (Z_R du - dp)/(Z_L + Z_R),   u* - u_R = (Z_L du + dp)/(Z_L + Z_R).
    Why: rho c of a cold gas (p -> 0) is -> 0, so the acoustic p* = (Z_R p_L + Z_L p_R + ...)/(Z_L + Z_R) of a
    hot particle next to a cold one is ~ p_cold: the hot gas pushes nothing and streams through the cold lattice
    (the Sedov blast's jets). Here p* -> the strong-shock ram pressure; for p_L = 20, p_R = 1e-6, rho = 1 at rest,
    gamma = 5/3 the step gives p* = 8.89 (exact Riemann solution 8.9; acoustic 0.0045). Equal to the acoustic Z for
    weak waves (w << c: Z = rho c + rho a w + O(w^2)). Swapping L and R swaps the two results bitwise (dp, du
    enter as z du + dp and z du - dp), so the pair terms keep their exact antisymmetry."""
    n_l, n_r, s = two_shock_scaled(z_l, rho_l, z_r, rho_r, dp_lr, du_lr, a)
    return n_l / s, n_r / s


@ti.func
def two_shock_scaled(z_l, rho_l, z_r, rho_r, dp_lr, du_lr, a):
    """two_shock_impedances without a division: (s Z_L, s Z_R, s) with s = rho_L c_L + rho_R c_R (the pair loops
    fold 1/s into their one common denominator, docs/performance.md §4)."""
    s = z_l + z_r
    q_l = a * rho_l * ti.max(z_r * du_lr - dp_lr, 0.0)   # s rho_L a w_L
    q_r = a * rho_r * ti.max(z_l * du_lr + dp_lr, 0.0)
    zl_s, zr_s = z_l * s, z_r * s
    return q_l + ti.sqrt(zl_s * zl_s + q_l * q_l), q_r + ti.sqrt(zr_s * zr_s + q_r * q_r), s


@ti.func
def split_pressure_inv(p_i, z_i, p_j, z_j, phi, inv_z):
    """physics.md §5, paper eqs. (13) and (16): p* = p*_a + p*_b with
    p*_a = (Z_j p_i + Z_i p_j)/(Z_i + Z_j)      (impedance-weighted mean)
    p*_b = -(Z_i Z_j/(Z_i + Z_j)) phi_ij if the pair approaches (phi < 0), else 0 (viscous part)
    phi_ij = h_ij (v_ij.x_ij)/(r^2 + eta^2) is Monaghan's; for equal states 2 p*_b/rho^2 equals Monaghan's
    Pi with alpha = 1, beta = 0. Symmetric in i and j."""
    return (z_j * p_i + z_i * p_j - z_i * z_j * ti.min(phi, 0.0)) * inv_z


@ti.func
def viscous_pressure_inv(z_i, z_j, phi, inv_z):
    """p*_b of split_pressure_inv alone (paper eq. 16): -(Z_i Z_j/(Z_i + Z_j)) min(phi_ij, 0). Symmetric in i
    and j (for a method that treats the viscous part apart: riemann-muscl-cg)."""
    return -z_i * z_j * ti.min(phi, 0.0) * inv_z


@ti.func
def contact_velocity(p_l, u_l, z_l, p_r, u_r, z_r):
    """u* alone (physics.md §4)."""
    return contact_velocity_inv(p_l, u_l, z_l, p_r, u_r, z_r, 1.0 / (z_l + z_r))


@ti.func
def acoustic_star(p_l, u_l, z_l, p_r, u_r, z_r):
    """physics.md §4: the linearised (acoustic) star state (p*, u*)."""
    inv_z = 1.0 / (z_l + z_r)
    return (acoustic_pressure_inv(p_l, z_l, p_r, z_r, u_l - u_r, inv_z),
            contact_velocity_inv(p_l, u_l, z_l, p_r, u_r, z_r, inv_z))


@ti.func
def split_star_pressure(p_i, z_i, p_j, z_j, phi):
    """physics.md §5: p*_a + p*_b (see split_pressure_inv)."""
    return split_pressure_inv(p_i, z_i, p_j, z_j, phi, 1.0 / (z_i + z_j))
