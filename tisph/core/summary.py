"""A per-step summary of the state in one launch: the minima of rho, p and u over their finite values, and the
total energy sum_i m_i (u_i + |v_i|^2 / 2) in float64 (the stability sweep's tracker, studies/stability.py,
calls it after every step; the five `to_numpy` copies it replaces cost ~1.2 ms a step, three times a 1D step
at N = 400-1000). The particles' energies are written in scene order and summed by NumPy (pairwise, as
Simulation.totals does: a sequential sum in the kernel had 10x its round-off, 1.5e-14 on wc-blast, and a
compensated one would not survive fast-math), so the energy does not depend on the memory order the
neighbour sort chose; one copy to the host instead of five."""
import taichi as ti

from .failure import is_finite


@ti.data_oriented
class StateSummary:
    def __init__(self, reals, eos):
        self.reals, self.eos = reals, eos
        self.slot = ti.field(ti.i32, shape=reals.n)  # memory index of the scene's particle k
        self.out = ti.field(ti.f64, shape=3)         # min rho, min p, min u
        self.energy = ti.field(ti.f64, shape=reals.n)  # m (u + |v|^2/2) of the scene's particle k

    @ti.kernel
    def _run(self):
        r = self.reals
        ti.loop_config(serialize=True)
        for i in range(r.n):
            self.slot[r.ident[i]] = i
        for q in ti.static(range(3)):
            self.out[q] = ti.math.inf
        ti.loop_config(serialize=True)
        for k in range(r.n):
            i = self.slot[k]
            rho, u = r.rho[i], r.u[i]
            p = self.eos.pressure(rho, u)
            for q, val in ti.static(enumerate((rho, p, u))):
                if is_finite(val):
                    self.out[q] = ti.min(self.out[q], ti.cast(val, ti.f64))
            v = ti.cast(r.v[i], ti.f64)
            self.energy[k] = ti.cast(r.m[i], ti.f64) * (ti.cast(u, ti.f64) + 0.5 * v.dot(v))

    def __call__(self):
        """(min rho, min p, min u, energy) now (inf for a minimum with no finite value)."""
        self._run()
        return tuple(float(self.out[q]) for q in range(3)) + (float(self.energy.to_numpy().sum()),)
