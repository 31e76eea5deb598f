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
  of the reconstructed states replaces rho c in p*_a, p*_b and u*; the pressures are reconstructed so that
  they never cross (reconstruction.ordered_midpoint_states: a reversed jump in u* cooled a cold particle
  below u = 0 ahead of the Noh shock), the velocity and the density with the pair-range clip;
- p*_a keeps the particles' own pressures (reconstructing them there overshoots at rarefaction heads, S5).
The limiter is multiplied by MAGMA2's close-pair switch (S2), so pairs closer than the local mean spacing get
the full first-order dissipation, and it is 0 for a particle and its own mirror image at a wall (S9): there the
pair limiter is blind (the image's slopes are the particle's own, reflected, so Phi_w = 1 whatever the flow),
and the wall's Riemann problem is solved from the particle's own state, as in `riemann`. Every reconstructed
quantity is a symmetric function of the pair (swapping i and j swaps the two midpoint values), so
p*_ij = p*_ji and u*_ij e_ij = u*_ji e_ji: momentum and total energy are conserved exactly in semi-discrete
form, as for `riemann`. Gradients: core/gradients.py (S1).
"""
import taichi as ti

from ..reconstruction import close_pair_factor, midpoint_states, ordered_midpoint_states, van_leer3
from ..riemann_solvers import contact_velocity_inv, split_pressure_inv, viscous_pressure_inv
from .base import eta_term
from .riemann import Riemann


@ti.data_oriented
class RiemannMUSCL(Riemann):
    name = "riemann-muscl"
    needs_gradients = True
    reconstruct_impedance = True
    heavy_pair = None  # a costly hook: the support tested first where that is faster (core/tuning.py)
    splits_dissipation = False  # True: pair_result also gets the coefficient of p*_b alone
    needs_pair_ids = True  # the pair views carry src_id: a particle's own mirror image is told apart (S9)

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
        limit = ti.select(si.src_id == sj.src_id, 0.0, limit)  # j is i's own mirror image (S9): first order
        # normal velocity (times r) and its slopes along x_ij
        w_i, w_j = si.v.dot(x_ij), sj.v.dot(x_ij)
        sw_i, sw_j = x_ij.dot(si.grad_v @ x_ij), x_ij.dot(sj.grad_v @ x_ij)
        sp_i, sp_j = si.grad_p.dot(x_ij), sj.grad_p.dot(x_ij)
        sr_i, sr_j = si.grad_rho.dot(x_ij), sj.grad_rho.dot(x_ij)
        phi_w, phi_p, phi_r = van_leer3(sw_i, sw_j, sp_i, sp_j, sr_i, sr_j)
        wl, wr = midpoint_states(w_i, w_j, sw_i, sw_j, limit * phi_w)
        pl, pr = ordered_midpoint_states(si.p, sj.p, sp_i, sp_j, limit * phi_p)
        rl, rr_ = midpoint_states(si.rho, sj.rho, sr_i, sr_j, limit * phi_r)
        z_i, z_j = si.rho * si.c, sj.rho * sj.c
        if ti.static(self.reconstruct_impedance):
            z_i = ti.sqrt(self.eos.gamma * pl * rl)     # Z = rho c of the reconstructed states
            z_j = ti.sqrt(self.eos.gamma * pr * rr_)
        d2 = eta_term(r2, hbar)
        rr = si.rho * sj.rho
        # two-shock impedances (physics.md §4a) from the reconstructed jumps
        z_i, z_j, inv = self.impedances(z_i, rl, z_j, rr_, pl - pr, (wr - wl) * inv_r, d2, rr)
        zs = z_i + z_j
        inv_z = inv * d2 * rr
        phi = hbar * (wl - wr) * (inv * zs * rr)    # phi_ij of eq. (16) from the reconstructed jump
        p_star = split_pressure_inv(si.p, z_i, sj.p, z_j, phi, inv_z)
        u_star = contact_velocity_inv(pl, -w_i * inv_r, z_i, pr, -w_j * inv_r, z_j, inv_z)
        coef = 2.0 * sj.m * p_star * (inv * zs * d2)  # 2 m_j p*/(rho_i rho_j)
        coef_b = 0.0
        if ti.static(self.splits_dissipation):  # the viscous part p*_b of p* alone (eq. 16), for pair_result
            coef_b = 2.0 * sj.m * viscous_pressure_inv(z_i, z_j, phi, inv_z) * (inv * zs * d2)
        return self.pair_result(si, sj, x_ij, r, inv_r, fw, coef, coef_b, w_i, u_star)

    @ti.func
    def pair_result(self, si, sj, x_ij, r, inv_r, fw, coef, coef_b, w_i, u_star):
        """(dv_i, du_i) from the pair's 2 m_j p*/(rho_i rho_j) and u*, with grad_i W_ij = fw x_ij (the hook a
        variant overrides to change the gradient; coef_b: the p*_b part of coef, if `splits_dissipation`)."""
        return -coef * fw * x_ij, coef * fw * (w_i + u_star * r)


@ti.data_oriented
class RiemannMUSCLCorrected(RiemannMUSCL):
    """`riemann-muscl-cg`: `riemann-muscl` with corrected kernel gradients in the momentum and energy equations
    (docs/second_order.md S7): in the terms of p*_a (the impedance-weighted pressure; p*_b, the dissipation,
    keeps the plain gradient along x_ij), grad_i W_ij becomes G_ij = g + Phi ((C_i + C_j)/2 g - g), g = F x_ij, where C
    is the inverse of the gradient pass's renormalisation matrix M (S1; the identity where M could not be
    inverted) and Phi = max(0, 1 - 10 (|p_i - p_j| / (p_i + p_j) + |rho_i - rho_j| / (rho_i + rho_j))), a
    continuous jump indicator (1 in smooth flow, 0 across a jump of 10 % or more). (C_i + C_j)/2 is
    symmetric in i and j, so G_ji = -G_ij: momentum and total energy stay conserved to round-off. G_ij's component
    along x_ij is floored at the plain gradient's (second_order.md S12): the correction may turn the pair's
    pressure force and lengthen it, never weaken its repulsion along the line of centres (where C shrinks along a
    compression it did, and two mirror particles in the implosion's corner gas came to 0.194 dx at n = 321;
    floored: 0.214 dx, and MG83 L1(rho) 0.0018 -> 0.0012). The floor is symmetric in i and j too. In smooth
    flow G removes most of the zeroth-order error of the SPH pressure-gradient sum that caps riemann-muscl's
    order on the Gresho vortex; at jumps (Phi -> 0) it is the plain kernel gradient. In 1D it is a little less
    accurate than riemann-muscl (MG83 L1(rho) 0.0012 against 0.0010): a variant for smooth multi-dimensional flow,
    not the default. A particle's pair with its own mirror image keeps the plain gradient (Phi = 0 there, S9), as
    it keeps riemann's first-order dissipation."""
    name = "riemann-muscl-cg"

    def pair_fields(self):
        d = dict(super().pair_fields())
        d["renorm"] = ti.types.matrix(self.dim, self.dim, float)  # C = M^-1 of the gradient pass (S1)
        return d

    splits_dissipation = True  # the corrected gradient multiplies p*_a only

    @ti.func
    def pair_result(self, si, sj, x_ij, r, inv_r, fw, coef, coef_b, w_i, u_star):
        g0 = fw * x_ij
        # smooth = 1 - 10 (|dp| / (p_i + p_j) + |drho| / (rho_i + rho_j)), floored at 0, with one division: a
        # continuous function of the pair's states (a limiter's sign test would flip with round-off where the
        # slopes vanish, and break the mirror symmetry of walled runs)
        ps, rs = si.p + sj.p, si.rho + sj.rho
        jump = (ti.abs(si.p - sj.p) * rs + ti.abs(si.rho - sj.rho) * ps) / (ps * rs)
        smooth = ti.max(1.0 - 10.0 * jump, 0.0)
        smooth = ti.select(si.src_id == sj.src_id, 0.0, smooth)  # own mirror image: plain gradient (S9)
        gw = g0 + smooth * ((0.5 * (si.renorm + sj.renorm)) @ g0 - g0)
        # G_ij's component along x_ij no weaker than the plain gradient's (fw r <= 0): the correction may turn and
        # lengthen the pair's pressure force, never shorten its repulsion along the line of centres
        par = gw.dot(x_ij) * inv_r
        gw += (ti.min(par, fw * r) - par) * inv_r * x_ij
        # the pressure part p*_a with G_ij, the viscous part p*_b with the plain gradient g0 along x_ij: its
        # heating is then coef_b (v_i - u* e_ij).g0 for each particle, as in riemann-muscl (with G_ij, whose
        # direction is not x_ij's, the tangential velocity difference entered it with either sign, and cooled
        # cold gas below u = 0: the Noh free edge at step 1). du_i = coef (v_i - u* e_ij).G, e_ij = -x_ij / r.
        coef_a = coef - coef_b
        dv = -coef_a * gw - coef_b * g0
        du = coef_a * (si.v.dot(gw) + u_star * x_ij.dot(gw) * inv_r) + coef_b * fw * (w_i + u_star * r)
        return dv, du
