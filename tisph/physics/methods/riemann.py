"""Riemann SPH: the pairwise acoustic Riemann solution in the momentum and energy equations.

Three variants (physics.md §5-7), one shared momentum form, eq. (17):
  dv_i/dt = -2 sum_j m_j p*_ij/(rho_i rho_j) grad_i W_ij
and the energy form eq. (18):
  du_i/dt = +2 sum_j m_j p*_ij/(rho_i rho_j) (v_i - u*_ij e_ij).grad_i W_ij
with i as the left state and e = e_ij = -x_ij/r (from i to j). This is Parshikov & Medin (2002).
The star states are the solver functions of tisph.physics.riemann_solvers (physics.md §4, §5), called with one
shared division 1/((Z_i + Z_j)(r^2 + eta^2) rho_i rho_j) per pair for speed.
"""
import taichi as ti

from ..riemann_solvers import acoustic_pressure_inv, contact_velocity_inv, split_pressure_inv, two_shock_scaled
from .base import Method, eta_term


@ti.data_oriented
class Riemann(Method):
    """`riemann` (physics.md §5, the default): split p* = p*_a + p*_b (eqs. 13, 16), line-of-centres u*, with
    the impedances Z of the config's `impedance` (physics.md §4a: two-shock by default, rho c as in the paper).
    Conserves momentum, angular momentum and total energy exactly in semi-discrete form."""
    name = "riemann"

    @ti.func
    def star_pressure(self, si, sj, z_i, z_j, inv_z, phi, du_lr):
        """Eqs. (13) + (16): p*_a = (Z_j p_i + Z_i p_j)/(Z_i + Z_j), p*_b = -Z_i Z_j/(Z_i + Z_j) min(phi, 0)."""
        return split_pressure_inv(si.p, z_i, sj.p, z_j, phi, inv_z)

    @ti.func
    def impedances(self, z_i, rho_i, z_j, rho_j, dp, du, d2, rr):
        """(Z_i, Z_j, 1/((Z_i + Z_j) d2 rr)) with one division: Z = rho c (acoustic) or the two-shock impedances
        of physics.md §4a from the given rho c (two_shock_scaled; with N = s (Z_i + Z_j) and D = 1/(s N d2 rr),
        1/s = D N d2 rr and 1/((Z_i + Z_j) d2 rr) = s^2 D). Symmetric in i and j, bitwise."""
        inv = 0.0
        if ti.static(self.impedance == "two-shock"):
            n_i, n_j, s = two_shock_scaled(z_i, rho_i, z_j, rho_j, dp, du, self.shock_a)
            ns = n_i + n_j
            dd = d2 * rr
            big = 1.0 / (s * ns * dd)
            inv_s = big * ns * dd
            z_i, z_j = n_i * inv_s, n_j * inv_s
            inv = s * s * big
        else:
            inv = 1.0 / ((z_i + z_j) * d2 * rr)
        return z_i, z_j, inv

    @ti.func
    def energy_velocity_term(self, si, sj, x_ij, inv_r, fw, z_i, z_j, inv_z):
        """(v_i - u* e_ij).grad_i W with u* = (Z_i u_L + Z_j u_R + p_i - p_j)/(Z_i + Z_j) along e_ij (physics.md §4);
        e_ij.grad_i W = -fw r."""
        u_l = -si.v.dot(x_ij) * inv_r
        u_r = -sj.v.dot(x_ij) * inv_r
        u_star = contact_velocity_inv(si.p, u_l, z_i, sj.p, u_r, z_j, inv_z)
        return fw * (si.v.dot(x_ij) + u_star * (x_ij.dot(x_ij) * inv_r))

    @ti.func
    def force_pair(self, si, sj, x_ij, r2, inv_r, hbar, fw):
        v_ij = si.v - sj.v
        du_lr = -v_ij.dot(x_ij) * inv_r                         # u_L - u_R along e_ij
        d2 = eta_term(r2, hbar)
        rr = si.rho * sj.rho
        z_i, z_j, inv = self.impedances(si.rho * si.c, si.rho, sj.rho * sj.c, sj.rho, si.p - sj.p, du_lr, d2, rr)
        zs = z_i + z_j
        inv_z = inv * d2 * rr
        phi = hbar * v_ij.dot(x_ij) * (inv * zs * rr)          # Monaghan's phi_ij (physics.md §0)
        p_star = self.star_pressure(si, sj, z_i, z_j, inv_z, phi, du_lr)
        coef = 2.0 * sj.m * p_star * (inv * zs * d2)          # 2 m_j p*/(rho_i rho_j)
        return -coef * fw * x_ij, coef * self.energy_velocity_term(si, sj, x_ij, inv_r, fw, z_i, z_j, inv_z)


@ti.data_oriented
class RiemannAcoustic(Riemann):
    """`riemann-acoustic` (physics.md §7, paper eqs. 6-11 unsplit): the full acoustic p* of §4 for every pair,
    approaching or not. It goes negative in strong rarefactions (the 123 problem): kept for the stability
    comparison, it shows why the paper switches the viscous part p*_b."""
    name = "riemann-acoustic"
    fixed_impedance = "acoustic"  # Z = rho c always: the paper's solver

    @ti.func
    def star_pressure(self, si, sj, z_i, z_j, inv_z, phi, du_lr):
        """Spec §4: p* = (Z_R p_L + Z_L p_R + Z_L Z_R (u_L - u_R))/(Z_L + Z_R), L = i, R = j."""
        return acoustic_pressure_inv(si.p, z_i, sj.p, z_j, du_lr, inv_z)


@ti.data_oriented
class RiemannPaper(Riemann):
    """`riemann-paper` (physics.md §6): the paper's literal per-axis energy equation (18) with eqs. (7), (8).
    For each axis a, L is the particle with the smaller x^a; V_k = v_k^a |x_ij^a|/r (eq. 8);
    (v^a)* = (Z_L V_L + Z_R V_R + p_L - p_R)/(Z_L + Z_R) (eq. 7);
    du_i/dt = 2 sum_j m_j p*_ij/(rho_i rho_j) sum_a [V_i - (v^a)*] dW_ij/dx_i^a.
    Equals `riemann` in 1D; in 2D/3D it does not conserve total energy (compression heating scaled by
    sum_a |cos theta_a|^3, about 0.85 on average in 2D). Faithful, for reproducing the paper; not default."""
    name = "riemann-paper"
    fixed_impedance = "acoustic"  # Z = rho c always: the paper's solver
    conserves_energy = False

    @ti.func
    def energy_velocity_term(self, si, sj, x_ij, inv_r, fw, z_i, z_j, inv_z):
        total = 0.0
        for a in ti.static(range(self.dim)):
            proj = ti.abs(x_ij[a]) * inv_r
            vi = si.v[a] * proj
            vj = sj.v[a] * proj
            side = ti.select(x_ij[a] < 0.0, 1.0, -1.0)  # +1: i is the left particle on axis a
            v_star = (z_i * vi + z_j * vj + side * (si.p - sj.p)) * inv_z
            total += (vi - v_star) * fw * x_ij[a]
        return total
