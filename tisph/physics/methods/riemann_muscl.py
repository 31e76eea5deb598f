"""`riemann-muscl`: Riemann SPH with limited linear reconstruction of the pair states (docs/second_order.md).

The `riemann` method (physics.md §5) evaluates the acoustic star state from the raw particle states, so its
dissipation is first order everywhere: p*_b ~ Z |u_L - u_R| and the conduction-like term (p_i - p_j) of u*
do not vanish in smooth flow. Here the states entering them are reconstructed to the pair midpoint along the
line of centres with the van Leer pair limiter (second_order.md S2, S3; MAGMA2, Rosswog 2020; Rosswog 2025,
CMES 143, 1713, who uses limited reconstruction in the dissipative terms of a Roe solver):

- normal velocity w = v . x_ij, slope x_ij . (grad v) x_ij: the jump w_i^R - w_j^L replaces v_ij . x_ij in
  Monaghan's phi of p*_b (eq. 16); it is O(h^2) in smooth flow, so p*_b vanishes at second order, and the
  limiter restores the first-order p*_b at shocks;
- pressure p and density rho: p^R - p^L replaces p_i - p_j in u* (physics.md §4), and Z = sqrt(gamma p rho)
  of the reconstructed states replaces rho c in p*_a, p*_b and u*;
- p*_a keeps the particles' own pressures (reconstructing them there overshoots at rarefaction heads, S5).
The limiter is multiplied by MAGMA2's close-pair switch (S2), so pairs closer than the local mean spacing get
the full first-order dissipation. Every reconstructed quantity is a symmetric function of the pair (swapping
i and j swaps the two midpoint values), so p*_ij = p*_ji and u*_ij e_ij = u*_ji e_ji: momentum and total
energy are conserved exactly in semi-discrete form, as for `riemann`. Gradients: core/gradients.py (S1).
"""
import taichi as ti

from ..reconstruction import close_pair_factor, midpoint_states, van_leer3
from ..riemann_solvers import contact_velocity_inv, split_pressure_inv
from .base import eta_term
from .riemann import Riemann


@ti.data_oriented
class RiemannMUSCL(Riemann):
    name = "riemann-muscl"
    needs_gradients = True
    reconstruct_impedance = True

    def pair_fields(self):
        d = self.dim
        return {"grad_v": ti.types.matrix(d, d, float),  # grad_v[k, l] = d v_k / d x_l (renormalised, S1)
                "grad_p": ti.types.vector(d, float),
                "grad_rho": ti.types.vector(d, float),
                "inv_spacing": float}                      # (rho / m)^(1/dim): 1 / the local mean spacing

    @ti.func
    def force_pair(self, si, sj, x_ij, r2, inv_r, hbar, fw):
        """Eqs. (17)-(18) of `riemann` with the reconstructed pair states of the module docstring."""
        r = r2 * inv_r
        limit = close_pair_factor(r, 0.5 * (si.inv_spacing + sj.inv_spacing))
        # normal velocity (times r) and its slopes along x_ij
        w_i, w_j = si.v.dot(x_ij), sj.v.dot(x_ij)
        sw_i, sw_j = x_ij.dot(si.grad_v @ x_ij), x_ij.dot(sj.grad_v @ x_ij)
        sp_i, sp_j = si.grad_p.dot(x_ij), sj.grad_p.dot(x_ij)
        sr_i, sr_j = si.grad_rho.dot(x_ij), sj.grad_rho.dot(x_ij)
        phi_w, phi_p, phi_r = van_leer3(sw_i, sw_j, sp_i, sp_j, sr_i, sr_j)
        wl, wr = midpoint_states(w_i, w_j, sw_i, sw_j, limit * phi_w)
        pl, pr = midpoint_states(si.p, sj.p, sp_i, sp_j, limit * phi_p)
        rl, rr_ = midpoint_states(si.rho, sj.rho, sr_i, sr_j, limit * phi_r)
        z_i, z_j = si.rho * si.c, sj.rho * sj.c
        if ti.static(self.reconstruct_impedance):
            z_i = ti.sqrt(self.eos.gamma * pl * rl)     # Z = rho c of the reconstructed states
            z_j = ti.sqrt(self.eos.gamma * pr * rr_)
        zs = z_i + z_j
        d2 = eta_term(r2, hbar)
        rr = si.rho * sj.rho
        inv = 1.0 / (zs * d2 * rr)
        inv_z = inv * d2 * rr
        phi = hbar * (wl - wr) * (inv * zs * rr)    # phi_ij of eq. (16) from the reconstructed jump
        p_star = split_pressure_inv(si.p, z_i, sj.p, z_j, phi, inv_z)
        u_star = contact_velocity_inv(pl, -w_i * inv_r, z_i, pr, -w_j * inv_r, z_j, inv_z)
        coef = 2.0 * sj.m * p_star * (inv * zs * d2)  # 2 m_j p*/(rho_i rho_j)
        return -coef * fw * x_ij, coef * fw * (w_i + u_star * r)
