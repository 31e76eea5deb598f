"""Traditional SPH with Monaghan artificial viscosity: the paper's eqs. (2), (3), (5); spec §3.

This set is Liu & Liu (2003) SPH: it conserves mass, momentum, angular momentum and total energy
sum m (u + |v|^2/2) in semi-discrete form.
"""
import taichi as ti

from .base import Method, monaghan_phi


@ti.data_oriented
class Classic(Method):
    name = "classic"

    @ti.func
    def force_pair(self, si, sj, x_ij, r2, hbar, grad):
        """dv_i/dt = -sum_j m_j ((p_i + p_j)/(rho_i rho_j) + Pi_ij) grad_i W_ij            (eq. 2)
        du_i/dt = 1/2 sum_j m_j ((p_i + p_j)/(rho_i rho_j) + Pi_ij) v_ij.grad_i W_ij        (eq. 3)
        Pi_ij = (-alpha cbar phi + beta phi^2)/rhobar for approaching pairs, else 0          (eq. 5)"""
        v_ij = si.v - sj.v
        phi = ti.min(monaghan_phi(v_ij, x_ij, r2, hbar), 0.0)  # 0 unless v_ij.x_ij < 0
        pi_ij = (-self.alpha * 0.5 * (si.c + sj.c) * phi + self.beta * phi * phi) / (0.5 * (si.rho + sj.rho))
        coef = sj.m * ((si.p + sj.p) / (si.rho * sj.rho) + pi_ij)
        return -coef * grad, 0.5 * coef * v_ij.dot(grad)
