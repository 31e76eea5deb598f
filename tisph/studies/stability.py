"""`python -m tisph.studies.stability`: every method on every problem chosen to break methods (issue 6).

Problems (PROBLEMS): the 1D Riemann presets of scenes/riemann_1d.py (sod, 123, strong-shock, wc-blast;
problems.md §3) and the sealed-box implosion of scenes/implosion.py (problems.md §2; not in the default
sweep: minutes per method). Each run is a Simulation in this process; Taichi is started once, and again when a
problem's sums need other arithmetic (the implosion's exact sums run with fast-math off, as in the CLI). A run
that fails (physics.md §10) is recorded with the step, time, particle, field and value of the failure, and
the sweep goes on. Measured for every run (definitions here, used in the report and docs/stability.md):

  result        completed, or the failure time and reason (SimulationFailure)
  min rho/p/u   minima over all particles and all steps: t = 0, every step, and the failing state
  NaN count     particles with a non-finite x, v, rho, u or p in the final (or failing) state
  energy drift  |E(t) - E(0)| / E(0), E = sum m (u + |v|^2/2) (Simulation.totals;
                tisph.analysis.metrics.relative_change), at the end (or the last step before the failure);
                the chart draws it after every step
  overshoot     1D, for each shock of the exact solution: max rho / rho_post - 1 and max p / p* - 1 over the
                particles from half-way between contact and shock to the shock + 2h (the shock half of the
                post-shock plateau and the smeared front, clear of the contact blip); nan without a shock
  contact blip  1D: tisph.analysis.metrics.contact_blip at the exact contact (problems.md §4)
  L1            1D: tisph.analysis.metrics.l1_error of rho, p, v over the scene's L1_WINDOW (both:
                tisph.reports.tube.state_errors, the tube report's own metrics)
  wall crossings particles that crossed a wall during a drift and were mirrored back (tisph/core/walls.py); without
                that reflection each would be a failure ("leaves the domain through a wall", physics.md §10)
Implosion only, at each frame time (see `contact_pressure_jump` and `mirror_symmetry_error`):
  contact dp    median over cross-contact neighbour pairs of |p_i - p_j| / mean(p_i, p_j); the table gives
                its mean over the frames of the second half of the run (t >= t_end/2: at t = 0 it is the
                physical initial jump, which splits into a shock and a rarefaction within t ~ 0.05) and its
                value at the end
  symmetry      max_i |q_i - q_mirror(i)| / max|q| for q = p, rho, mirror(i) = the particle that started
                at the mirror position of i across x = y (tisph.analysis.metrics.symmetry_error)
Radial problems (noh, sedov, sedov3d: scenes/noh.py and scenes/sedov.py, problems.md §6-7; not in the default
sweep), at --n-noh, --n-sedov, --n-sedov3d particles per side, to the scenes' end times: the scene's
error_norms (tisph/reports/radial.py) of the end state of a completed run:
  rho_core      Noh: mean rho over r < 0.1 (exact 16; wall heating lowers it)
  shock err     shock radius (half height of the binned density front) / exact - 1
  peak ratio    Sedov: peak binned density / the strong-shock density (g+1)/(g-1)
  L1 rho        Noh: volume-weighted over r < 0.4; Sedov: over r < 1.2 R (particles)
  escaped       particles outside the box of an open boundary (Noh)
Outputs under --out (default runs/stability/): stability.md, stability.csv, stability.json,
stability.png (result and energy drift), h_mode_123.png, implosion.png for an implosion sweep, and
radial_<problem>.png (density profiles of every method against the exact one) for the radial problems.

    python -m tisph.studies.stability                         # 1D sweep at n = 400 (a few minutes on 2 cores)
    python -m tisph.studies.stability --problems implosion --methods classic riemann --n-2d 81 --t-end-2d 2.5
    python -m tisph.studies.stability --problems noh sedov sedov3d     # the radial problems (~15 min)
"""
import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

from .. import backend
from ..analysis.metrics import mirror_partners, mirror_position_error, relative_change, symmetry_error
from ..core.simulation import Simulation
from ..core.summary import StateSummary
from ..errors import SimulationFailure, StepLimitReached, TisphError
from ..physics.methods import METHODS
from ..reports.tube import state_errors
from ..scene import SCENES_DIR, load_scene
from . import run_dir
from .stability_report import describe, write_outputs


@dataclasses.dataclass(frozen=True)
class Problem:
    scene: str           # file name under scenes/
    sets: tuple = ()     # --set overrides that select it
    kind: str = "tube"   # "tube": 1D against the exact solution; "implosion": 2D frame-time metrics


PROBLEMS = {
    "sod": Problem("riemann_1d.py", (("problem", "sod"),)),
    "123": Problem("riemann_1d.py", (("problem", "123"),)),
    "strong-shock": Problem("riemann_1d.py", (("problem", "strong-shock"),)),
    "wc-blast": Problem("riemann_1d.py", (("problem", "wc-blast"),)),
    "implosion": Problem("implosion.py", (("stills", ""),), kind="implosion"),
    "noh": Problem("noh.py", (("stills", ""),), kind="radial"),
    "sedov": Problem("sedov.py", (("stills", ""),), kind="radial"),
    "sedov3d": Problem("sedov.py", (("geometry", "spherical"), ("stills", "")), kind="radial"),
}
RADIAL_N = {"noh": 50, "sedov": 64, "sedov3d": 20}  # default particles per side of the radial problems
DEFAULT_PROBLEMS = ("sod", "123", "strong-shock", "wc-blast")
STEP_SERIES_MAX = 4000  # points of the per-step energy series kept in stability.json (evenly thinned)


# ---------------------------------------------------------------- per-step tracking
class Tracker:
    """Minima of rho, p, u and the total energy after every step (the Simulation.run on_step hook)."""

    def __init__(self, sim):
        self.eos = sim.eos
        self.min = dict(rho=np.inf, p=np.inf, u=np.inf)
        self.t, self.energy = [], []
        self.summary = StateSummary(sim.reals, sim.eos)  # one launch a step (core/summary.py)
        self(sim)

    def observe(self, rho, u):
        p = self.eos.pressure_np(rho, u)
        for key, q in (("rho", rho), ("p", p), ("u", u)):
            q = q[np.isfinite(q)]
            if q.size:
                self.min[key] = min(self.min[key], float(q.min()))

    def __call__(self, sim):
        rho, p, u, energy = self.summary()
        for key, q in (("rho", rho), ("p", p), ("u", u)):
            self.min[key] = min(self.min[key], q)
        self.t.append(sim.t)
        self.energy.append(energy)

    def drift(self):
        e = np.asarray(self.energy)
        return relative_change(e[0], e)


# ---------------------------------------------------------------- 1D metrics
def shock_overshoot(x, rho, p, h, ex, t):
    """(max rho / rho_post - 1, max p / p* - 1) behind each shock of the exact solution `ex`: over the
    particles between the middle of the post-shock plateau (half-way from the contact to the shock, clear of
    the contact blip) and the shock + 2h (its smeared front); (nan, nan) without a shock."""
    waves = ex.wave_positions(t)
    over_rho, over_p = [], []
    for side, rho_post in (("left", ex.rho_star_left), ("right", ex.rho_star_right)):
        if waves[f"{side}_shock_speed"] is None:
            continue
        front = waves[f"{side}_head"]
        mid = 0.5 * (front + waves["contact"])
        sel = (x > mid) & (x < front + 2 * h) if side == "right" else (x < mid) & (x > front - 2 * h)
        if sel.any():
            over_rho.append(rho[sel].max() / rho_post - 1.0)
            over_p.append(p[sel].max() / ex.p_star - 1.0)
    return (max(over_rho), max(over_p)) if over_rho else (float("nan"), float("nan"))


def tube_metrics(scene, cfg, st):
    """L1 of rho, p, v, contact blip (reports.tube.state_errors) and shock overshoot of a 1D state at time
    st['t']; {} without an exact solution."""
    out = state_errors(scene, cfg, st)
    if out:
        ex = scene.hook("exact_solver", "the shock overshoot")(cfg)
        out["overshoot_rho"], out["overshoot_p"] = shock_overshoot(st["x"][:, 0], st["rho"], st["p"], st["h"], ex,
                                                                   st["t"])
    return out


# ---------------------------------------------------------------- implosion metrics
def mirror_symmetry_error(st, partner):
    """problems.md §4 with the mirror partner fixed at t = 0 (metrics.mirror_partners of the initial lattice):
    max over q = p, rho of metrics.symmetry_error, and the position error metrics.mirror_position_error."""
    err = max(symmetry_error(st["x"], st[q], partner=partner) for q in ("p", "rho"))
    return err, mirror_position_error(st["x"], partner)


def contact_pressure_jump(x, p, low, radius, chunk=512):
    """The pressure jump across the contact between the originally-low and -high gas. Cross-contact pairs:
    (i low, j high) with |x_i - x_j| < radius. Returns (median, 90th percentile) over those pairs of
    |p_i - p_j| / ((p_i + p_j)/2), and their number. The exact pressure is continuous across a contact, so
    this is 0 for an exact solution; SPH's spurious contact oscillations show up as a finite jump."""
    xl, xh, pl, ph = x[low], x[~low], p[low], p[~low]
    jumps = []
    for k in range(0, len(xl), chunk):
        d2 = ((xl[k:k + chunk, None, :] - xh[None, :, :]) ** 2).sum(axis=2)
        i, j = np.nonzero(d2 < radius * radius)
        a, b = pl[k + i], ph[j]
        jumps.append(np.abs(a - b) / (0.5 * (a + b)))
    jumps = np.concatenate(jumps) if jumps else np.zeros(0)
    if jumps.size == 0:
        return float("nan"), float("nan"), 0
    return float(np.median(jumps)), float(np.percentile(jumps, 90)), int(jumps.size)


def implosion_frame(st, low, partner, radius):
    """The frame-time implosion metrics of state `st` (see contact_pressure_jump, mirror_symmetry_error)."""
    med, p90, pairs = contact_pressure_jump(st["x"], st["p"], low, radius)
    sym, sym_x = mirror_symmetry_error(st, partner)
    return dict(t=st["t"], contact_dp=med, contact_dp90=p90, contact_pairs=pairs, symmetry=sym,
                symmetry_x=sym_x)


# ---------------------------------------------------------------- one run
def run_one(problem, method, *, n, h_mode=None, t_end=None, frames=None, keep=()):
    """Run `method` on PROBLEMS[problem]; returns (row, extra): the table row, and the series and states
    for the charts (energy after every step, implosion frames, states at the times in `keep` and at the end)."""
    prob = PROBLEMS[problem]
    scene = load_scene(SCENES_DIR / prob.scene)
    sets = list(prob.sets) + [("n", n)]
    sets += [("h_mode", h_mode)] if h_mode else []
    sets += [("t_end", t_end)] if t_end else []
    sets += [("frames", frames)] if frames else []
    cfg = scene.resolve(sets)
    init = scene.initial_state(cfg)
    row = dict(problem=problem, h_mode=cfg.h_mode, method=method, n=len(init.m), t_end=cfg.t_end,
               status="completed", t_reached=0.0, failure=None, steps=0)
    extra = dict(states={}, frames=[])
    t0 = time.perf_counter()
    try:
        sim = Simulation(cfg, init, method=method)
    except SimulationFailure as exc:  # the initial state itself breaks the failure check
        row.update(status="failed", failure=_failure(exc), wall_s=time.perf_counter() - t0)
        return row, extra
    track = Tracker(sim)
    implosion = prob.kind == "implosion"
    if implosion:
        x0 = np.asarray(init.x, float)
        low = scene.hook("low_region", "the contact diagnostic")(cfg, x0)
        partner = mirror_partners(x0)
        radius = float(np.max(init.h))  # cross-contact pairs: within one smoothing length
        extra["frames"].append(implosion_frame(sim.state(), low, partner, radius))
    times = sorted(set(cfg.output_times()) | {t for t in keep if t < cfg.t_end})
    try:
        for t_out in times:
            sim.run(t_out, on_step=track)
            st = sim.state()
            if implosion and t_out in cfg.output_times():
                extra["frames"].append(implosion_frame(st, low, partner, radius))
            if t_out in keep:
                extra["states"][t_out] = _slim(st)
    except SimulationFailure as exc:
        row.update(status="failed", failure=_failure(exc))
    except StepLimitReached as exc:
        row.update(status="stopped", failure=dict(reason=str(exc)))
    st = sim.state()
    extra["states"]["end"] = _slim(st)
    track.observe(st["rho"], st["u"])  # the failing state too (its negative u or p is the point)
    finite = np.isfinite(st["rho"]) & np.isfinite(st["u"]) & np.isfinite(st["p"])
    finite &= np.isfinite(st["x"]).all(axis=1) & np.isfinite(st["v"]).all(axis=1)
    drift = track.drift()
    row.update(t_reached=sim.t, steps=sim.steps, wall_s=time.perf_counter() - t0, nan_count=int((~finite).sum()),
               min_rho=track.min["rho"], min_p=track.min["p"], min_u=track.min["u"],
               energy_drift=float(drift[-1]), energy_drift_max=float(drift.max()),
               wall_crossings=sim.wall_crossings)
    if row["status"] == "completed" and prob.kind == "tube":
        row.update(tube_metrics(scene, cfg, st))
    if row["status"] == "completed" and prob.kind == "radial":
        row.update(scene.hook("error_norms", "the stability sweep")(cfg, st))
    if implosion and extra["frames"]:
        f = extra["frames"]
        late = [q["contact_dp"] for q in f if q["t"] >= 0.5 * cfg.t_end]  # after the start-up waves
        row.update(contact_dp_late=float(np.mean(late)) if late else float("nan"),
                   contact_dp_end=f[-1]["contact_dp"], symmetry_max=max(q["symmetry"] for q in f),
                   symmetry_end=f[-1]["symmetry"])
    keep_every = max(1, len(track.t) // STEP_SERIES_MAX)
    extra.update(t=np.asarray(track.t)[::keep_every], drift=drift[::keep_every], cfg=cfg, scene=scene)
    return row, extra


def _failure(exc):
    return dict(step=exc.step, time=exc.time, particle=exc.particle, field=exc.field,
                value=exc.value if np.isscalar(exc.value) else list(exc.value), position=exc.position,
                reason=str(exc))


def _slim(st):
    return {k: np.array(st[k]) for k in ("x", "v", "m", "rho", "p", "u", "h", "t")}


# ---------------------------------------------------------------- the sweep
def problem_sums(problem):
    """The neighbour sums (config.SUMS) that the problem's scene runs with."""
    prob = PROBLEMS[problem]
    return load_scene(SCENES_DIR / prob.scene).resolve(list(prob.sets)).sums


def sweep(problems, methods, *, n, n_2d, t_end_2d, frames_2d, h_compare=("123",), keep_2d=(), n_radial=None,
          log=print, for_sums=None):
    """All runs of a sweep; returns (rows, extras) in run order. h_compare: the 1D problems also run with
    constant h (h frozen at its initial value) beside the scene's adaptive h. n_radial: particles per side of
    the radial problems (noh, sedov, sedov3d; default RADIAL_N), which run to their scenes' end times.
    for_sums(sums): called before each problem with its scene's `sums` (main restarts Taichi with the
    arithmetic those sums need: exact sums run with fast-math off, as in the CLI, core/sums.py)."""
    rows, extras = [], []
    n_radial = dict(RADIAL_N, **(n_radial or {}))
    for problem in problems:
        kind = PROBLEMS[problem].kind
        if for_sums is not None:
            for_sums(problem_sums(problem))
        h_modes = [None] + (["constant"] if problem in h_compare and kind == "tube" else [])
        for h_mode in h_modes:
            for method in methods:
                kw = (dict(n=n_2d, t_end=t_end_2d, frames=frames_2d, keep=keep_2d) if kind == "implosion" else
                      dict(n=n_radial[problem], frames=4) if kind == "radial" else dict(n=n, h_mode=h_mode))
                row, extra = run_one(problem, method, **kw)
                rows.append(row)
                extras.append(extra)
                log(f"{problem:12s} {row['h_mode']:8s} {method:16s} {describe(row)}  "
                    f"({row['steps']} steps, {row['wall_s']:.1f} s)")
    return rows, extras


def build_parser():
    p = argparse.ArgumentParser(prog="python -m tisph.studies.stability", description=__doc__.splitlines()[0])
    p.add_argument("--problems", nargs="+", default=list(DEFAULT_PROBLEMS), choices=list(PROBLEMS))
    p.add_argument("--methods", nargs="+", default=list(METHODS), choices=list(METHODS))
    p.add_argument("--n", type=int, default=400, help="1D resolution: particles in [0, 1] (default 400)")
    p.add_argument("--h-compare", nargs="*", default=["123"], metavar="PROBLEM",
                   help="1D problems also run with constant h (default: 123)")
    p.add_argument("--n-2d", type=int, default=41, help="implosion particles per side (default 41)")
    p.add_argument("--t-end-2d", type=float, default=2.5, help="implosion end time (default 2.5)")
    p.add_argument("--frames-2d", type=int, default=50, help="implosion frame times for its metrics")
    p.add_argument("--keep-2d", type=float, nargs="*", default=[0.6, 1.5],
                   help="implosion times whose states are drawn beside the end state")
    for name, n_side in RADIAL_N.items():
        p.add_argument(f"--n-{name}", type=int, default=n_side, help=f"{name} particles per side (default {n_side})")
    p.add_argument("--arch", default="cpu", choices=list(backend.ARCHS))
    p.add_argument("--fp", default="f64")
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--out", default=str(run_dir("stability")), help="output directory (default runs/stability)")
    p.add_argument("--quiet", action="store_true")
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    log = (lambda *a: None) if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    from ..core.sums import fast_math_for
    started = {}

    def for_sums(sums):
        """(Re)start Taichi when a problem's sums need other arithmetic than the running one (backend.init is
        the one place that starts it; a restart costs ~1 s, the kernels come from the offline cache)."""
        fm = fast_math_for(sums)
        if started.get("fast_math", "none") != fm:
            started.update(fast_math=fm, info=backend.init(args.arch, args.fp, threads=args.threads,
                                                           fast_math=fm, quiet=True))

    try:
        for_sums(problem_sums(args.problems[0]))
        info = started["info"]
        log(f"tisph.studies.stability on {info['arch']} ({info['fp']}): {', '.join(args.problems)} x "
            f"{', '.join(args.methods)}")
        rows, extras = sweep(args.problems, args.methods, n=args.n, n_2d=args.n_2d, t_end_2d=args.t_end_2d,
                             frames_2d=args.frames_2d, h_compare=tuple(args.h_compare),
                             keep_2d=tuple(args.keep_2d), log=log, for_sums=for_sums,
                             n_radial={k: getattr(args, f"n_{k}") for k in RADIAL_N})
        paths = write_outputs(rows, extras, Path(args.out), backend=info, argv=argv or sys.argv[1:])
    except TisphError as exc:
        print(f"tisph.studies.stability: error: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        print(paths["table"].read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
