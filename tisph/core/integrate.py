"""Time integration: kick-drift-kick leapfrog with a velocity (and energy) predictor, physics.md §9.

One force evaluation per step, second order (Price et al. 2018, "Phantom", PASA 35, e031, §2.3.2, eqs. 64-67;
Springel 2005 for the KDK form):
  v_half = v^n + dt/2 a^n,  u_half = u^n + dt/2 du^n,   x^{n+1} = x^n + dt v_half
  predicted v* = v^n + dt a^n, u* = u^n + dt du^n  ->  forces a^{n+1}, du^{n+1} at (x^{n+1}, v*, u*)
  v^{n+1} = v_half + dt/2 a^{n+1},  u^{n+1} = u_half + dt/2 du^{n+1}
with one change that makes the total energy exact in time (physics.md §9a): every method's rates satisfy
sum_i m_i (du_i + a_i.v_i) = 0 at the velocities v_i they were evaluated with (the pairwise exchange of total
energy, e.g. Inutsuka 2002 eq. 44's p* v* flux), so each kick gives particle i the thermal energy
  dt/2 (du_i + a_i.v_i  -  a_i.vbar_i),   vbar_i = the mean of its velocities before and after that kick:
its share of the pairwise total-energy flux minus the kinetic energy the kick gave it. The kicks' kinetic and
thermal changes then cancel in the sum to round-off for any dt (the compatible energy update of Caramana et
al. 1998, JCP 146, 227, per particle); the change to u is O(dt^2 a^2) a step, so the scheme stays second
order. `w_i = a_i.v_i` at the evaluation velocity is stored by the force's kick for the next half kick.
Time step (physics.md §9, Monaghan 1997): dt = C_cfl min_i h_i / max_j v_sig,ij.
"""
import taichi as ti


@ti.data_oriented
class Leapfrog:
    name = "kdk"

    def __init__(self, serial=False):
        self.serial = serial  # light loops serial at small N (core/loops.py)

    @ti.kernel
    def kick_drift(self, r: ti.template(), walls: ti.template(), dt: float) -> ti.i32:
        """Half kick, drift, predictor; then walls.reflect_i (walls.py "Crossing"). Returns the number of
        particles that crossed a wall. One kernel: launches cost ~0.15 ms each at small N."""
        return self.kick_drift_loops(r, walls, dt)

    @ti.func
    def kick_drift_loops(self, r: ti.template(), walls: ti.template(), dt):
        crossed = 0
        ti.loop_config(serialize=self.serial)
        for i in range(r.n):
            if dt > 0.0:  # dt = 0 (the fused step's priming call, simulation.py) changes nothing
                r.v_half[i] = r.v[i] + 0.5 * dt * r.a[i]
                vbar = 0.5 * (r.v[i] + r.v_half[i])
                r.u_half[i] = r.u[i] + 0.5 * dt * (r.du[i] + r.w[i] - r.a[i].dot(vbar))
                r.x[i] = r.x[i] + dt * r.v_half[i]
                r.v[i] = r.v[i] + dt * r.a[i]      # predictor: the velocity the force pass sees
                r.u[i] = r.u[i] + dt * r.du[i]
                crossed += walls.reflect_i(r, i)
        return crossed

    @ti.kernel
    def kick(self, r: ti.template(), check: ti.template(), dt: float) -> ti.i32:
        """Second half kick; then the failure check (failure.py); returns the first bad index or -1."""
        return self.kick_loops(r, check, dt)

    @ti.func
    def kick_loops(self, r: ti.template(), check: ti.template(), dt):
        bad = r.n
        ti.loop_config(serialize=self.serial)
        for i in range(r.n):
            r.w[i] = r.a[i].dot(r.v[i])  # r.v: the predicted velocity the force pass saw
            if dt > 0.0:  # dt = 0 (priming): only w, as store_work
                v_new = r.v_half[i] + 0.5 * dt * r.a[i]
                vbar = 0.5 * (r.v_half[i] + v_new)
                r.v[i] = v_new
                r.u[i] = r.u_half[i] + 0.5 * dt * (r.du[i] + r.w[i] - r.a[i].dot(vbar))
            if check.is_bad(r, i):
                ti.atomic_min(bad, i)
        return -1 if bad == r.n else bad

    @ti.kernel
    def store_work(self, r: ti.template()):
        """w_i = a_i.v_i after a force pass at v (the first one; later ones: `kick` stores it)."""
        ti.loop_config(serialize=self.serial)
        for i in range(r.n):
            r.w[i] = r.a[i].dot(r.v[i])

    @ti.func
    def cfl_dt_i(self, r: ti.template(), i, cfl):
        """C_cfl h_i / v_sig,i, with v_sig,i = max_j v_sig,ij from the force pass (inf if no pair; NaN
        propagates, so a broken state cannot pass as a large dt)."""
        vs = r.vsig[i]
        return ti.select(vs == 0.0, ti.math.inf, cfl * r.h[i] / vs)

