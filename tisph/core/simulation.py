"""Simulation: particle state + neighbour grid + walls + method + integrator; `run` steps to output times.

A step (physics.md §9): kick-drift, rebuild neighbours (sort reals by cell, regenerate and bin ghosts), density and
EOS, ghost state, force pass, kick, failure check (physics.md §10), next CFL time step, adaptive h.
"""
import math

import numpy as np
import taichi as ti

from ..physics.eos import IdealGas
from ..backend import check_field_room
from ..errors import SimulationFailure, StepLimitReached
from .box import Box
from .gradients import GradientPass
from .failure import FailureCheck
from .fused_step import FusedStep
from . import pair_list
from .pair_list import PairList, pair_list_capacity
from .integrate import Leapfrog
from .loops import light_serial, pair_serial
from ..physics.kernels import make_kernel
from ..physics.methods import make_method
from .neighbours import CellGrid, max_cells_for
from .particles import GhostParticles, RealParticles
from .passes import Passes
from .tuning import compact_pairs, skip_beyond_support
from .walls import MirrorWalls


PAIR_LIST = True  # the step's first collecting pass records its pairs, the later ones replay them (core/pair_list.py)
FUSE_STEPS = True  # small N on the CPU: a step in two launches, three in 2D and 3D (core/fused_step.py)
UNIFORM_H_PATH = True  # one h everywhere, for the whole run: hbar_ij = h_i in the pair passes (passes.py `hbar`)


def _power_of_root2(x, up):
    """The power of 2^(1/8) next above (up) or below x, exactly on the right side of x."""
    k = math.ceil(8.0 * math.log2(x)) if up else math.floor(8.0 * math.log2(x))
    while (2.0 ** (k / 8.0) < x) if up else (2.0 ** (k / 8.0) > x):
        k += 1 if up else -1
    return 2.0 ** (k / 8.0)


class Simulation:
    def __init__(self, cfg, initial, method=None):
        """`initial` is a scene's InitialState; `method` overrides cfg.method."""
        check_field_room()  # a clear error where Taichi would crash (backend.py)
        self.cfg = cfg
        self.method_name = method or cfg.method
        self.dim = cfg.dim
        self.eos = IdealGas(cfg.gamma)
        self.kernel = make_kernel(cfg.kernel, cfg.dim)
        self.method = make_method(self.method_name, dim=cfg.dim, eos=self.eos, alpha=cfg.alpha, beta=cfg.beta,
                                  impedance=cfg.impedance)
        st = initial.validated(cfg, self.eos)
        self.n = len(st["m"])
        self.serial = light_serial(self.n)  # light loops serial at small N on the CPU (core/loops.py)
        self.extra = self.method.pair_fields()  # the method's per-particle pair fields (gradients), if any
        # lagged gradients (core/gradients.py): the force pass computes them for the next step, so they are state
        self.lagged = self.method.needs_gradients and cfg.gradients == "lagged"
        self.reals = RealParticles(cfg.dim, self.n, self.extra, serial=self.serial, carried=self.lagged)
        self.reals.load(x=st["x"], v=st["v"], m=st["m"], u=st["u"], h=st["h"])
        self.adaptive = cfg.h_mode == "adaptive"
        # one h for every particle and the whole run: the pair passes use h_i for hbar_ij (passes.py `hbar`)
        self.uniform_h = UNIFORM_H_PATH and not self.adaptive and bool(np.all(st["h"] == st["h"][0]))
        self.h_max = float(st["h"].max())
        self.h_min = float(st["h"].min())
        self._h_max = ti.field(float, shape=())
        self._h_min = ti.field(float, shape=())
        # adaptive h may shrink under compression: allocate cells for half the smallest initial support,
        # capped near the particle count (past the cap the cells grow wider: slower, never wrong)
        r_small = self.kernel.support * float(st["h"].min()) * (0.5 if self.adaptive else 1.0)
        self.box = Box.of(cfg)
        need = max_cells_for(self.box, r_small)
        # variable reach (per-cell search range, neighbours.update_reach) for adaptive h, in every dimension (1D
        # too since its light loops run serially in one launch: Sod 1000 riemann 6.2 -> 3.4 s, core/loops.py)
        self.variable_reach = self.adaptive
        self.grid = CellGrid(self.box, self.n, min(need, 4 * self.n + 4096), variable_reach=self.variable_reach,
                             serial=self.serial)
        # ghosts within each particle's reach (walls.py, "Which ghosts")
        self.walls = MirrorWalls(self.box, self.kernel.support, serial=self.serial,
                                 copy_u=cfg.density == "energy" or cfg.conduction > 0.0)
        self.exact_sums = cfg.sums == "exact"  # order-independent neighbour sums (core/sums.py)
        compact = compact_pairs(self.n)  # the CPU at N >= 4000: pairs collected before the hooks (core/tuning.py)
        self.gradients = (GradientPass(dim=cfg.dim, kernel=self.kernel, grid=self.grid, exact_sums=self.exact_sums,
                                       serial=pair_serial(self.n, cfg.dim), uniform_h=self.uniform_h,
                                       skip_beyond_support=skip_beyond_support(self.method), compact=compact)
                          if self.method.needs_gradients else None)
        if self.lagged:
            self.gradients.make_lagged(self.n, self.extra)
        self.passes = Passes(dim=cfg.dim, kernel=self.kernel, eos=self.eos, method=self.method,
                             grid=self.grid, adaptive_h=self.adaptive, eta_h=cfg.eta_h,
                             exact_sums=self.exact_sums, serial=pair_serial(self.n, cfg.dim),
                             uniform_h=self.uniform_h, density=cfg.density, conduction=cfg.conduction,
                             conduction_speed=cfg.conduction_speed, compact=compact,
                             lagged=self.gradients if self.lagged else None)
        self.pairs = self._pair_list(compact) if PAIR_LIST else None
        self._fallbacks = 0  # particles that used the plain SPH gradient (core/gradients.py), summed
        self.integrator = Leapfrog(serial=self.serial)
        self.check = FailureCheck(self.box)
        # the first ghost set holds twice the initial state's ghosts (counted in NumPy): the step's kernels are
        # compiled for a particle set, so a set that grew at the first step compiled them twice (a small-N
        # Simulation's fused step: 25-40 % of its cold construction, benchmarks/NOTES.md, fifteenth session); grown
        # (and retried) by _neighbours if the ghosts still outgrow it
        n_ghosts0 = self.walls.count_np(st["x"], st["h"], self.kernel.support * self.h_max)
        self.ghosts = GhostParticles(cfg.dim, 2 * n_ghosts0 + 64, self.extra)
        self.t, self.steps, self.dt = 0.0, 0, None
        self._crossings = 0  # particles reflected at a wall so far (walls.py, "Crossing")
        self.n_ghosts = 0
        self._grid_key = None  # (largest support, cell width) the grid was last set for
        # small N on the CPU: a step in two or three launches (core/fused_step.py), the same bits
        self.fuse = FUSE_STEPS and self.serial
        self.fused = None  # built for the ghosts in use (_fused_for)
        self._prime()

    # ------------------------------------------------------------------ neighbours and passes
    def _pair_list(self, compact):
        """The step's pair list (core/pair_list.py) if two passes or more collect their pairs: the first records,
        the later ones replay; None otherwise (one walk a step: nothing to share) and where it would need more than
        pair_list.MAX_SLOTS."""
        passes = ([(self.passes, "density_role")] if self.passes.compact_density else []) + \
            ([(self.gradients, "role")] if self.gradients is not None and not self.lagged and compact else []) + \
            ([(self.passes, "force_role")] if compact else [])
        capacity = pair_list_capacity(self.box, self.n, self.kernel.support * self.h_max, self.variable_reach)
        if len(passes) < 2 or capacity > pair_list.MAX_SLOTS:
            return None
        # its slot count runs as the pair passes do (in parallel but for a very small pair count)
        pairs = PairList(self.grid, self.n, capacity, serial=pair_serial(self.n, self.dim))
        for k, (owner, attr) in enumerate(passes):
            owner.pairs = pairs
            setattr(owner, attr, "record" if k == 0 else "replay")
        return pairs

    def _support_and_width(self):
        """(largest support, grid key): the key is the (padding, cell width) of the neighbour grid. Constant h:
        (support, None), cells of support / reach. Adaptive h: cells sized for the smallest support, each
        searching as far as its cell needs (variable reach), with the padding rounded up and the width down
        to powers of 2^(1/8), so that the grid is set again only when h_max or h_min crosses one (with a
        per-cell reach any width is exact, and a wider padding only holds more empty cells); a function of
        the state alone, so a restart gets the same grid."""
        radius = self.kernel.support * self.h_max
        if not self.variable_reach:
            return radius, (radius, None)
        return radius, (_power_of_root2(radius, up=True),
                        _power_of_root2(self.kernel.support * self.h_min / self.grid.reach, up=False))

    def _set_grid(self, key):
        if key != self._grid_key:
            self.grid.set_support(*key)
            self._grid_key = key

    def _neighbours(self):
        radius, key = self._support_and_width()
        self._set_grid(key)
        self.grid.sort_reals(self.reals)
        n = self.walls.generate(self.reals, self.ghosts, radius)
        if n > self.ghosts.capacity:  # grow and retry: never drop a ghost
            self.ghosts = GhostParticles(self.dim, 2 * n, self.extra)
            n = self.walls.generate(self.reals, self.ghosts, radius)
        self.n_ghosts = n
        self.grid.sort_ghosts(self.ghosts, n)
        self.walls.fill_geometry(self.reals, self.ghosts, n)
        if self.variable_reach:
            self.grid.update_reach(self.reals, self.ghosts, n, self.kernel.support)

    def _fused_for(self, ghosts):
        """The fused step's kernels (core/fused_step.py) for these ghosts, if this run fuses its step."""
        if self.fuse and (self.fused is None or self.fused.ghosts is not ghosts):
            self.fused = FusedStep(reals=self.reals, ghosts=ghosts, integrator=self.integrator, grid=self.grid,
                                   walls=self.walls, passes=self.passes, gradients=self.gradients,
                                   check=self.check, support=self.kernel.support, h_max=self._h_max,
                                   h_min=self._h_min, counts=None if self.fused is None else self.fused.counts,
                                   saved=None if self.fused is None else self.fused.saved, split=self.dim > 1)

    def _evaluate(self):
        """Density + EOS, ghost state, [gradients,] force pass, for the current positions and predicted v, u."""
        if self.fuse:
            self._fused_for(self.ghosts)
            self.fused.evaluate(self.n_ghosts)
            return
        self._summed(self.passes.density, self.passes.rho_sum)
        self.walls.fill_state(self.reals, self.ghosts, self.n_ghosts)
        if self.gradients is not None:
            if not self.lagged:
                self._fallbacks += self._summed(self.gradients.run, self.gradients.sums)
            self.walls.fill_gradients(self.reals, self.ghosts, self.n_ghosts)
        self._summed(self.passes.force, self.passes.force_sum)
        if self.lagged:  # the gradients of this state, for the next step (core/gradients.py)
            self._fallbacks += self.gradients.commit(self.reals)

    def _summed(self, run, sums):
        """One pass; with exact sums re-run (at most twice) while its units do not fit its terms (core/sums.py)."""
        out = run(self.reals, self.ghosts)
        for _ in range(2):
            if not sums.settle():
                break
            out = run(self.reals, self.ghosts)
        return out

    def _after_forces(self):
        # adaptive h (physics.md §1): updated once per step from the latest summation density, used from the
        # next step on, so the neighbour grid built for h_max stays valid through a step
        self.dt = self.passes.finish_step(self.reals, self.integrator, self.cfg.cfl, self._h_max, self._h_min)
        if self.adaptive:
            self.h_max = float(self._h_max[None])
            self.h_min = float(self._h_min[None])

    def _prime(self):
        if self.fuse:
            self._fused_prime()
            return
        self._neighbours()
        if self.lagged:  # the initial state's gradients first: one more evaluation, not counted
            self._evaluate()
            self._fallbacks = 0
        self._evaluate()
        self.integrator.store_work(self.reals)
        self._raise_if_failed()
        self._after_forces()

    def step(self, dt):
        if self.fuse:
            self._fused_step(dt)
            return
        self._crossings += self.integrator.kick_drift(self.reals, self.walls, dt)
        self._neighbours()
        self._evaluate()
        bad = self.integrator.kick(self.reals, self.check, dt)
        self.t += dt
        self.steps += 1
        self._raise_if_failed(bad)
        self._after_forces()

    def _fused_prime(self):
        """`_prime` with the fused kernels, which compiles them before the first step: with dt = 0 the kicks
        change nothing (integrate.py) but the second stores w = a.v, as store_work does, and checks the
        state, as first_bad does."""
        if self.lagged:  # the initial state's gradients first (as `_prime`): one more evaluation, not counted
            self._fused_advance_evaluate(0.0)
            self.fused.counts[1] = 0
        self._fused_advance_evaluate(0.0)
        self._fused_finish(self.fused.finish(0.0, self.cfg.cfl))

    def _fused_step(self, dt):
        """`step` in two launches, three in 2D and 3D (core/fused_step.py): the same loops in the same order."""
        self._fused_advance_evaluate(dt)
        bad = self.fused.finish(dt, self.cfg.cfl)
        self.t += dt
        self.steps += 1
        self._fused_finish(bad)

    def _fused_advance_evaluate(self, dt):
        """The fused advance and evaluate. Too many ghosts: grow them and generate again, as `_neighbours`
        does. Exact sums: settle the passes' units in pass order (density, [gradients,] force) up to the first
        that changed, at most twice each as `_summed` does; if one did, the step again from its saved start
        (that pass and the later ones run again, the later keeping their units)."""
        radius, key = self._support_and_width()
        self._set_grid(key)
        in_order = [self.passes.rho_sum] + ([self.gradients.sums] if self.gradients is not None else []) + \
            [self.passes.force_sum]
        reruns = [0] * len(in_order)
        while True:
            self._fused_for(self.ghosts)
            n = self.fused.advance_evaluate(dt, radius)
            if n > self.ghosts.capacity:  # grow, generate again and evaluate: never drop a ghost
                self.ghosts = GhostParticles(self.dim, 2 * n, self.extra)
                n = self.walls.generate(self.reals, self.ghosts, radius)
                self._fused_for(self.ghosts)
                self.fused.evaluate(n)
            self.n_ghosts = n
            changed = next((k for k, sums in enumerate(in_order)
                            if self.exact_sums and reruns[k] < 2 and sums.settle()), None)
            if changed is None:
                return
            reruns[changed] += 1
            self.fused.restore()

    def _fused_finish(self, bad):
        self._raise_if_failed(bad)
        self.dt = float(self.fused.dt_next[None])
        if self.adaptive:
            self.h_max = float(self._h_max[None])
            self.h_min = float(self._h_min[None])

    @property
    def wall_crossings(self):
        """Particles reflected at a wall so far (walls.py, "Crossing")."""
        return self._crossings + (0 if self.fused is None else int(self.fused.counts[0]))

    @property
    def gradient_fallbacks(self):
        """Particle evaluations that used the plain SPH gradient (core/gradients.py), summed over the run."""
        return self._fallbacks + (0 if self.fused is None else int(self.fused.counts[1]))

    def _raise_if_failed(self, bad=None):
        if bad is None:
            bad = self.check.first_bad(self.reals)
        if bad >= 0:
            field, value = self.check.diagnose(self.reals, bad, self.eos)
            ident = int(self.reals.ident[bad])
            raise SimulationFailure(step=self.steps, time=self.t, particle=ident, field=field, value=value,
                                    position=self.reals.x[bad].to_numpy().tolist(), method=self.method_name)
        if not (self.dt is None or np.isfinite(self.dt)):
            raise SimulationFailure(step=self.steps, time=self.t, particle=-1, field="dt", value=self.dt,
                                    method=self.method_name)

    # ------------------------------------------------------------------ running
    def run(self, until, on_step=None):
        """Step until t == `until` exactly (the last step is shortened to land on it)."""
        while self.t < until:
            if self.steps >= self.cfg.max_steps:
                raise StepLimitReached(f"stopped at max_steps = {self.cfg.max_steps}, t = {self.t:.6g}")
            dt = min(self.dt, until - self.t)
            # a CFL step that underflows (dt < 1e-12 of the run's time scale) would never end: a failure
            if not np.isfinite(dt) or dt <= 0 or self.dt < 1e-12 * self.cfg.t_end:
                raise SimulationFailure(step=self.steps, time=self.t, particle=-1, field="dt", value=dt,
                                        method=self.method_name)
            if until - (self.t + dt) < 1e-12 * max(until, 1.0):
                dt = until - self.t
                self.step(dt)
                self.t = until
            else:
                self.step(dt)
            if on_step is not None:
                on_step(self)

    def state(self, order="ident"):
        """NumPy copies of the real particles, sorted by scene index (`order='ident'`) or in memory
        order. p and c are recomputed from the final (kicked) u and the summation density."""
        d = self.reals.to_numpy()
        if order == "ident":
            perm = np.argsort(d["ident"], kind="stable")
            d = {k: v[perm] for k, v in d.items()}
        d["p"] = self.eos.pressure_np(d["rho"], d["u"])
        d["t"], d["step"] = self.t, self.steps
        return d

    def totals(self):
        """Total mass, momentum (dim,) and energy sum m (u + |v|^2/2) of the real particles (float64), summed in
        scene order, so that the totals do not depend on the memory order the neighbour sort chose."""
        d = self.reals.to_numpy(("m", "v", "u", "ident"))
        order = np.argsort(d["ident"], kind="stable")
        m, v, u = (d[k][order].astype(np.float64) for k in ("m", "v", "u"))
        return dict(mass=m.sum(), momentum=(m[:, None] * v).sum(axis=0),
                    energy=float((m * (u + 0.5 * (v * v).sum(axis=1))).sum()))

    def snapshot(self):
        """Everything needed to restart bitwise: the evolved fields in memory order, t, step and dt."""
        d = self.reals.to_numpy(("x", "v", "m", "u", "h", "a", "du", "w", "ident", "rho"))
        d.update(t=self.t, step=self.steps, dt=self.dt, h_max=self.h_max, method=self.method_name)
        for key, sums in self._sums().items():  # exact sums: their units are state (core/sums.py)
            if sums.units is not None:
                d[key] = sums.units
        if self.lagged:  # lagged gradients are state too (core/gradients.py)
            d.update({"pair_" + name: f.to_numpy() for name, f in self.reals.pair.items()})
        return d

    def _sums(self):
        out = dict(units_rho=self.passes.rho_sum, units_force=self.passes.force_sum)
        if self.gradients is not None:
            out["units_grad"] = self.gradients.sums
        return out

    def restore(self, snap):
        self.reals.load(x=snap["x"], v=snap["v"], m=snap["m"], u=snap["u"], h=snap["h"], ident=snap["ident"],
                        a=snap["a"], du=snap["du"], w=snap["w"],
                        # the summation density of the snapshot: the next step recomputes it first, but the
                        # state (p for diagnostics) between restore and that step must be the snapshot's
                        rho=snap["rho"])
        self.t, self.steps = float(snap["t"]), int(snap["step"])
        self.dt, self.h_max = float(snap["dt"]), float(snap["h_max"])
        self.h_min = float(np.min(snap["h"]))  # = finish_step's minimum of the same h
        for key, sums in self._sums().items():
            if key in snap:
                sums.restore_units(snap[key])
        if self.lagged:
            missing = [name for name in self.reals.pair if "pair_" + name not in snap]
            if missing:
                from ..errors import ConfigError
                raise ConfigError(f"this snapshot holds no lagged gradients ({', '.join(missing)}): it was written "
                                  "with gradients=pass or by an older tisph; restart it with --set gradients=pass")
            for name, f in self.reals.pair.items():
                f.from_numpy(np.ascontiguousarray(snap["pair_" + name]))

    def closest_pair(self):
        """The smallest distance between two real particles now (within the support; inf if no pair)."""
        return float(np.sqrt(self.passes.nearest(self.reals, self.ghosts)))

    def count_pairs(self):
        """Ordered pairs (i, j != i) inside the support, reals and ghosts, at the current state."""
        return int(self.passes.count_pairs(self.reals, self.ghosts))
