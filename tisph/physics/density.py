"""The density estimate of the density pass (the names are tisph.config.DENSITIES): the paper's mass-weighted sum, or its energy-weighted form.

`mass` (the paper's eq. 1):   rho_i = sum_j m_j W_ij.
`energy` (the pressure-energy, or "density-independent", estimate: Ritchie & Thomas 2001, MNRAS 323, 743;
Saitoh & Makino 2013, ApJ 768, 44, "DISPH" with y = p; Hopkins 2013, MNRAS 428, 2840, "pressure-energy"):

    q_i = sum_j m_j u_j W_ij,    p_i = (gamma - 1) q_i,    rho_i = q_i / u_i

the kernel sum is taken of the internal energy per volume, (gamma - 1)^-1 p, which is continuous across a
contact, instead of the mass per volume, which jumps there. With particles of unequal mass (the implosion's
8:1 gases on one lattice) eq. (1) smooths the density jump over the kernel, so each side of the contact gets
a wrong volume V = m / rho and, through p = (gamma - 1) rho u, a wrong pressure: the pressure blip and the
"surface tension" of standard SPH. The energy-weighted sum keeps the pressure smooth and puts the jump into
rho_i = q_i / u_i, particle by particle. The pair terms of every tisph method are unchanged: they read rho only
through the volumes V = m / rho (the Riemann methods' m_j p* / (rho_i rho_j) = p* V_i V_j / m_i is the volume
form DISPH derives, and Yuasa & Mori 2023, New Astronomy, "GDISPH", combine DISPH with a Riemann solver),
and momentum and total energy stay conserved to round-off for any density (the pair sums stay antisymmetric).
It needs u > 0 (rho_i = q_i / u_i): cold gas (Noh, Sedov) keeps eq. (1). docs/physics.md §2a.
"""
import taichi as ti


@ti.func
def energy_weight(m_j, u_j):
    """The weight of W_ij in the energy-weighted density sum, m_j u_j (eq. 1's is m_j)."""
    return m_j * u_j


@ti.func
def from_sum(energy: ti.template(), q_i, u_i):
    """rho_i from the density sum q_i: q_i itself (eq. 1) or q_i / u_i (energy-weighted: then the EOS's
    p_i = (gamma - 1) rho_i u_i is (gamma - 1) q_i, the smoothed energy density)."""
    rho = q_i
    if ti.static(energy):
        rho = q_i / u_i
    return rho
