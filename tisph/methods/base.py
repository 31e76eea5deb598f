"""The method protocol: what a method adds to the one force pass (style rule 2).

A method is a small `@ti.data_oriented` object with one pure pair hook

    force_pair(si, sj, x_ij, r2, hbar, grad) -> (dv_i, du_i)

the contributions of neighbour j to dv_i/dt and du_i/dt. `si`, `sj` are particle structs with members
x, v, m, rho, p, c, h; x_ij = x_i - x_j, r2 = |x_ij|^2, hbar = (h_i + h_j)/2 and grad = grad_i W(x_ij, hbar).
Density (eq. 1), the EOS, the signal velocity and the loop itself are shared (tisph/passes.py).
"""
import taichi as ti


@ti.func
def unit_towards_j(x_ij, r2):
    """e_ij = (x_j - x_i)/r, pointing from i to j (spec §0); 0 for the self pair (r = 0), whose kernel
    gradient is 0 anyway. Computed from r2 so that e_ji = -e_ij exactly."""
    return -x_ij / ti.sqrt(ti.max(r2, 1e-300 if ti.static(ti.lang.impl.get_runtime().default_fp == ti.f64)
                                        else 1e-30))


@ti.func
def monaghan_phi(v_ij, x_ij, r2, hbar):
    """phi_ij = hbar (v_ij.x_ij)/(r^2 + eta^2), eta = 0.1 hbar (spec §0; the paper's phi regulariser)."""
    eta = 0.1 * hbar
    return hbar * v_ij.dot(x_ij) / (r2 + eta * eta)


class Method:
    """Base for methods: holds the EOS and the scene's viscosity constants as compile-time numbers."""
    name = "base"
    conserves_energy = True  # total energy rate is zero in semi-discrete form

    def __init__(self, *, dim, eos, alpha=1.0, beta=1.0):
        self.dim, self.eos, self.alpha, self.beta = dim, eos, float(alpha), float(beta)
