"""Riemann SPH: the pairwise acoustic Riemann solution in the momentum and energy equations.

Three variants (spec §5-7), one shared momentum form, eq. (17):
  dv_i/dt = -2 sum_j m_j p*_ij/(rho_i rho_j) grad_i W_ij
and the energy form eq. (18):
  du_i/dt = +2 sum_j m_j p*_ij/(rho_i rho_j) (v_i - u*_ij e_ij).grad_i W_ij
with i as the left state and e = e_ij (from i to j). This is Parshikov & Medin (2002).
"""
import taichi as ti

from ..riemann_solvers import acoustic_star, contact_velocity, split_star_pressure
from .base import Method, monaghan_phi, unit_towards_j


@ti.data_oriented
class Riemann(Method):
    """`riemann` (spec §5, the default): split p* = p*_a + p*_b (eqs. 13, 16), line-of-centres u*.
    Conserves momentum, angular momentum and total energy exactly in semi-discrete form."""
    name = "riemann"

    @ti.func
    def star_pressure(self, si, sj, x_ij, r2, hbar, e):
        phi = monaghan_phi(si.v - sj.v, x_ij, r2, hbar)
        return split_star_pressure(si.p, si.rho * si.c, sj.p, sj.rho * sj.c, phi)

    @ti.func
    def energy_velocity_term(self, si, sj, x_ij, r2, grad, e):
        """(v_i - u* e_ij).grad_i W, u* from spec §4 along e_ij."""
        u_star = contact_velocity(si.p, si.v.dot(e), si.rho * si.c, sj.p, sj.v.dot(e), sj.rho * sj.c)
        return (si.v - u_star * e).dot(grad)

    @ti.func
    def force_pair(self, si, sj, x_ij, r2, hbar, grad):
        e = unit_towards_j(x_ij, r2)
        coef = 2.0 * sj.m * self.star_pressure(si, sj, x_ij, r2, hbar, e) / (si.rho * sj.rho)
        return -coef * grad, coef * self.energy_velocity_term(si, sj, x_ij, r2, grad, e)


@ti.data_oriented
class RiemannAcoustic(Riemann):
    """`riemann-acoustic` (spec §7, paper eqs. 6-11 unsplit): the full acoustic p* of §4 for every pair,
    approaching or not. It goes negative in strong rarefactions (the 123 problem): kept for the stability
    comparison, it shows why the paper switches the viscous part p*_b."""
    name = "riemann-acoustic"

    @ti.func
    def star_pressure(self, si, sj, x_ij, r2, hbar, e):
        p_star, _ = acoustic_star(si.p, si.v.dot(e), si.rho * si.c, sj.p, sj.v.dot(e), sj.rho * sj.c)
        return p_star


@ti.data_oriented
class RiemannPaper(Riemann):
    """`riemann-paper` (spec §6): the paper's literal per-axis energy equation (18) with eqs. (7), (8).
    For each axis a, L is the particle with the smaller x^a; V_k = v_k^a |x_ij^a|/r (eq. 8);
    (v^a)* = (Z_L V_L + Z_R V_R + p_L - p_R)/(Z_L + Z_R) (eq. 7);
    du_i/dt = 2 sum_j m_j p*_ij/(rho_i rho_j) sum_a [V_i - (v^a)*] dW_ij/dx_i^a.
    Equals `riemann` in 1D; in 2D/3D it does not conserve total energy (compression heating scaled by
    sum_a |cos theta_a|^3, about 0.85 on average in 2D). Faithful, for reproducing the paper; not default."""
    name = "riemann-paper"
    conserves_energy = False

    @ti.func
    def energy_velocity_term(self, si, sj, x_ij, r2, grad, e):
        z_i = si.rho * si.c
        z_j = sj.rho * sj.c
        inv_r = 1.0 / ti.sqrt(ti.max(r2, 1e-30))
        total = 0.0
        for a in ti.static(range(self.dim)):
            proj = ti.abs(x_ij[a]) * inv_r
            vi = si.v[a] * proj
            vj = sj.v[a] * proj
            side = ti.select(x_ij[a] < 0.0, 1.0, -1.0)  # +1: i is the left particle on axis a
            v_star = (z_i * vi + z_j * vj + side * (si.p - sj.p)) / (z_i + z_j)
            total += (vi - v_star) * grad[a]
        return total
