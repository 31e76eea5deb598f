"""The method protocol: what a method adds to the one force pass (docs/design.md rule 2).

A method is a small `@ti.data_oriented` object with one pure pair hook

    force_pair(si, sj, x_ij, r2, inv_r, hbar, fw) -> (dv_i, du_i)

the contributions of neighbour j to dv_i/dt and du_i/dt. `si`, `sj` are particle structs with members
x, v, m, rho, p, c, h, plus the per-particle fields the method names in `pair_fields` (e.g. the gradients of
a second-order method: the particle sets then allocate them, the gradient pass fills them, and the walls
mirror them onto the ghosts); x_ij = x_i - x_j, r2 = |x_ij|^2, inv_r = 1/r (0 for the self pair), hbar = (h_i + h_j)/2
and fw = F(r, hbar) with grad_i W_ij = fw x_ij. Density (eq. 1), the EOS, the signal velocity and the loop
itself are shared (tisph/core/passes.py).

Cost note: divisions dominate the pair loop (docs/performance.md §4), so each hook makes exactly one,
a common denominator whose parts are recovered by multiplication. Every pair quantity is formed from
symmetric combinations (x + y with x, y swapped gives the same bits), so the pair forces stay exactly
antisymmetric.
"""
import taichi as ti


@ti.func
def monaghan_phi(v_ij, x_ij, r2, hbar):
    """phi_ij = hbar (v_ij.x_ij)/(r^2 + eta^2), eta = 0.1 hbar (physics.md §0; the paper's phi regulariser)."""
    eta = 0.1 * hbar
    return hbar * v_ij.dot(x_ij) / (r2 + eta * eta)


@ti.func
def eta_term(r2, hbar):
    """r^2 + eta^2 with eta = 0.1 hbar: the denominator of phi_ij (physics.md §0)."""
    return r2 + 0.01 * hbar * hbar


class Method:
    """Base for methods: holds the EOS and the scene's viscosity constants as compile-time numbers."""
    name = "base"
    conserves_energy = True  # total energy rate is zero in semi-discrete form
    needs_gradients = False  # True: the gradient pass (core/gradients.py) runs before the force pass
    heavy_pair = False       # True: the force and gradient passes test the support before the hook; None: a
                             # costly hook, tested first where that is faster (core/tuning.py)
    fixed_impedance = None   # a name from config.IMPEDANCES that this method always uses (None: the config's)

    def __init__(self, *, dim, eos, alpha=1.0, beta=1.0, impedance="acoustic"):
        self.dim, self.eos, self.alpha, self.beta = dim, eos, float(alpha), float(beta)
        # "acoustic" | "two-shock": how the Riemann methods form Z (config.IMPEDANCES, riemann_solvers.py)
        self.impedance = self.fixed_impedance or impedance
        self.shock_a = 0.25 * (eos.gamma + 1.0)  # the ideal-gas Hugoniot's slope (gamma + 1)/4 (physics.md §4a)

    def pair_fields(self):
        """Extra per-particle fields the pair hook reads, name -> Taichi type (none for first-order methods)."""
        return {}
