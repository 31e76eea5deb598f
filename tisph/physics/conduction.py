"""Artificial thermal conduction: a pair term of the energy equation that lets heat leave the stagnation point of a
converging flow (the "wall heating" of Noh 1987, J. Comput. Phys. 72, 78, who proposed an artificial heat flux
for it). SPH form of Price (2008, J. Comput. Phys. 227, 10040, eq. 28; Price et al. 2018, PASA 35, e031, eq. 43):

    du_i/dt += sum_j m_j alpha_u v_u (u_i - u_j) / rho_ij  e_ij . grad_i W_ij

with 1/rho_ij = (1/rho_i + 1/rho_j)/2 (the mean specific volume) and e_ij . grad_i W_ij = fw r (< 0 inside the
support, so heat flows from the hotter particle to the colder one). The pair term is exactly antisymmetric in
m_i du_i, so total energy stays conserved to round-off, and it is zero where u is uniform.
The signal speed v_u (tisph.config.CONDUCTIONS):
  `velocity`: v_u = max(0, -v_ij . e_ij), the approach speed (Wadsley et al. 2008, MNRAS 387, 427; Price et al.
              2018 use |v_ij . e_ij| for self-gravitating gas): it acts where the flow converges, in shocks, and
              vanishes in a gas at rest, so a contact in pressure equilibrium is left sharp.
  `pressure`: v_u = sqrt(|p_i - p_j| / rho_ij) (Price 2008): it acts across pressure jumps and vanishes at a
              contact in pressure equilibrium (Price's choice for the Kelvin-Helmholtz contact).
docs/physics.md §3a.
"""
import taichi as ti


@ti.func
def signal_speed(kind: ti.template(), v_ij, x_ij, inv_r, dp, vol_ij):
    """v_u of the pair (see the module): `velocity` or `pressure`; symmetric in i and j bit for bit
    (v_ij . x_ij and |dp| are)."""
    vu = 0.0
    if ti.static(kind == "velocity"):
        vu = ti.max(0.0, -v_ij.dot(x_ij) * inv_r)
    else:
        vu = ti.sqrt(ti.abs(dp) * vol_ij)
    return vu


@ti.func
def conduction_du(kind: ti.template(), alpha_u, m_j, u_i, u_j, rho_i, rho_j, dp, v_ij, x_ij, r2, inv_r, fw):
    """Price (2008) eq. 28: m_j alpha_u v_u (u_i - u_j)/rho_ij e_ij.grad_i W_ij, e_ij.grad_i W = fw r,
    1/rho_ij = (rho_i + rho_j)/(2 rho_i rho_j) (one division)."""
    vol_ij = 0.5 * (rho_i + rho_j) / (rho_i * rho_j)
    vu = signal_speed(kind, v_ij, x_ij, inv_r, dp, vol_ij)
    return m_j * alpha_u * vu * (u_i - u_j) * vol_ij * fw * (r2 * inv_r)
