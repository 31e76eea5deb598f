"""Accuracy against speed (issue 5): a sweep of methods, resolutions, precisions and backends, and the peer.
Problems with exact answers and PySPH's Sod, Noh, Sedov; results, charts and tables under runs/bench/ (or --out;
bench_report writes them).

Problems (PROBLEMS): mg83 (scenes/shock_tube.py), sod (scenes/riemann_1d.py problem=sod), tube2d (MG83 as a
planar problem in a walled 2D box, built here), implosion (scenes/implosion.py: its diagonal at t = 0.05
against its exact_diagonal hook), noh and sedov (scenes/noh.py, scenes/sedov.py: the scenes' error_norms,
tisph/reports/radial.py). Metrics: tisph.analysis.metrics.tube_errors (problems.md §4). Per point:
`setup_s` = Simulation() + first step (the compiles); `solve_s` = median over runs of steps 2..end (a repeat
restores the t = 0 snapshot: no compiling); particle-steps/s = N (steps - 1)/solve_s; pairs/s = 2 passes x
mean(pairs at t = 0 and at the end) x (steps - 1)/solve_s; loadavg and others' share of the cores (0.25 s,
tisph.studies.load) before each run. Each (backend, precision) runs in its own subprocess; a backend that
does not start is skipped, never replaced. With sedov, cpu f64 also times 3D Sedov steps at 47^3 = 103823 particles
(run_sedov3d). The peer column: PySPH's own sod, noh, sedov at the same N and end time (studies/pysph_peer.py).

    python -m tisph.studies.bench     # default sweep (15-20 min on 2 shared cores); --quick 1-2 min; --full ~1 h
"""
import argparse
import functools
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from ..analysis.metrics import tube_errors
from ..lattice import cell_centred
from ..scene import SCENES_DIR, load_scene
from . import run_dir
from .load import load_probe, machine_load, timed

OUT = run_dir("bench")


# ---------------------------------------------------------------------------------------------- problems
def _scene(name):
    return load_scene(SCENES_DIR / name)


def _tube_errors(ex, window, exact):
    """Evaluator of a tube state (1D, or planar 2D: the profile along x) against exact(x, t) -> (rho, v, p),
    with the contact of the ExactRiemann `ex`."""
    return lambda st: tube_errors(st["x"][:, 0], st["rho"], st["p"], st["v"][:, 0], st["h"],
                                  exact(st["x"][:, 0], st["t"]), window, ex.wave_positions(st["t"])["contact"],
                                  ex.p_star)


def _scene_tube(sc, cfg):
    """The tube evaluator of a 1D scene from its hooks: exact, exact_solver, L1_WINDOW."""
    exact = sc.hook("exact", "the bench")
    return _tube_errors(sc.hook("exact_solver", "the bench")(cfg), sc.hook("L1_WINDOW", "the bench"),
                        lambda x, t: exact(cfg, x, t))


def build_mg83(n):
    sc = _scene("shock_tube.py")
    cfg = sc.resolve([("n", n)])
    return cfg, sc.initial_state(cfg), _scene_tube(sc, cfg), "scene"


def build_sod(n):
    """scenes/riemann_1d.py with problem=sod: [0, 1], walls, (1, 0, 1) | (0.125, 0, 0.1) at x0 = 0.5, equal-mass
    lattice, adaptive h (eta_h 1.5), Gaussian, t = 0.2."""
    sc = _scene("riemann_1d.py")
    cfg = sc.resolve([("problem", "sod"), ("n", n)])
    return cfg, sc.initial_state(cfg), _scene_tube(sc, cfg), "riemann_1d"


def build_tube2d(n):
    """MG83 as a planar problem: box (-0.6, 0.6) x (0, W), walls on all sides, cell-centred lattices of equal
    mass (spacing d = 0.6/n left, 2d right: density 1 : 0.25), W = 2kd, k = max(4, round(n/30)): the mirror
    walls make the width irrelevant to the flow, but they reflect once, so W must exceed the support (3 h = 7.8 d
    on the right). Adaptive h (eta_h 1.3). The profile along x is compared with the exact 1D solution of
    scenes/shock_tube.py (its states: the exact_solver hook's left and right)."""
    from ..config import SimConfig
    from ..scene import InitialState
    sc = _scene("shock_tube.py")
    n = 2 * (n // 2)
    d, k = 0.6 / n, max(4, int(round(n / 30)))
    # cell centres in units of the spacing (i + 1/2, j + 1/2), scaled: the spacing is exactly d (2d) on both axes
    unit = lambda counts: cell_centred((0.0, 0.0), counts, counts)[0]  # noqa: E731
    x = np.concatenate([(-0.6, 0.0) + unit((n, 2 * k)) * d, unit((n // 2, k)) * (2 * d)])
    left = x[:, 0] < 0.0
    cfg = SimConfig(dim=2, box_lo=(-0.6, 0.0), box_hi=(0.6, 2 * k * d), walls=(True, True), kernel="gaussian",
                    h_mode="adaptive", eta_h=1.3, n=n, t_end=0.2, cfl=0.3)
    ex = sc.hook("exact_solver", "the bench's tube2d")(cfg)
    init = InitialState(x=x, v=np.zeros_like(x), m=np.full(len(x), d * d),
                        rho=np.where(left, ex.left[0], ex.right[0]), p=np.where(left, ex.left[2], ex.right[2]))
    return cfg, init, _tube_errors(ex, sc.hook("L1_WINDOW", "the bench's tube2d"), ex.sample), "inline"


def build_implosion(n):
    """The quarter box at t = 0.05: the particles of the lattice diagonal (the scene's on_diagonal hook,
    |x - y| < dx/2, which stay on it by symmetry), s = (x + y)/sqrt 2, against the exact_diagonal hook over the window of
    tests/test_implosion.py, s in (0.05, 0.25). The contact of the blip: the planar Riemann problem of the
    initial jump, its high and low states read from the scene's initial state (low_region hook)."""
    from ..analysis.exact_riemann import ExactRiemann
    sc = _scene("implosion.py")
    cfg = sc.resolve([("n", n), ("t_end", 0.05)])
    init = sc.initial_state(cfg)
    low = sc.hook("low_region", "the bench's implosion")(cfg, np.asarray(init.x, float))
    high_state, low_state = ((float(init.rho[k]), 0.0, float(init.p[k])) for k in
                             (np.flatnonzero(~low)[0], np.flatnonzero(low)[0]))
    diagonal = sc.hook("exact_diagonal", "the bench's implosion")
    on_diagonal = sc.hook("on_diagonal", "the bench's implosion")
    # exact_diagonal's planar problem: high state at s > s0 = 0.15/sqrt 2, solved in the mirrored coordinate -s
    ex = ExactRiemann(high_state, low_state, cfg.gamma, x0=-0.15 / np.sqrt(2.0))

    def errors(st):
        on, s = on_diagonal(cfg, st["x"])
        return tube_errors(s, st["rho"][on], st["p"][on], st["v"][on].sum(axis=1) / np.sqrt(2.0), st["h"][on],
                           diagonal(cfg, s, st["t"]), (0.05, 0.25), -ex.wave_positions(st["t"])["contact"], ex.p_star)
    return cfg, init, errors, "scene"


def build_radial(scene, l1_key, n):
    """scenes/noh.py (PySPH's set-up, open boundary, t = 0.6; L1_rho over r < 0.4) or scenes/sedov.py (2D, walled,
    t = 0.1; L1_rho = L1_rho_bins, radial shells for r < 1.2 R) at n^2 particles. Errors: the scene's error_norms
    (tisph/reports/radial.py: rho_core, shock radius, peak density, energy), the particle L1 as L1_rho_particles."""
    sc = _scene(scene)
    cfg, norms = sc.resolve([("n", n), ("stills", "")]), sc.hook("error_norms", "the bench")

    def errors(st, **kw):
        out = dict(norms(cfg, st, **kw))
        out["L1_rho_particles"], out["L1_rho"] = out["L1_rho"], out[l1_key]
        return out
    return cfg, sc.initial_state(cfg), errors, "scene"


# name -> (builder, dim, the scene's n per plan); N spans >= 1.5 decades in the default and full plans
PROBLEMS = {
    "mg83": (build_mg83, 1, dict(quick=(64, 152, 362), default=(64, 152, 362, 861, 2048),
                                 full=(64, 152, 362, 861, 2048, 4864))),
    "sod": (build_sod, 1, dict(quick=(63, 153, 360), default=(63, 153, 360, 864, 2052),
                               full=(63, 153, 360, 864, 2052, 4869))),
    "tube2d": (build_tube2d, 2, dict(quick=(24, 48), default=(24, 48, 96, 180, 310),
                                     full=(24, 48, 96, 180, 310, 480))),
    "implosion": (build_implosion, 2, dict(quick=(15, 25), default=(25, 41, 61, 91, 141),
                                           full=(25, 41, 61, 91, 141, 201))),
    "noh": (functools.partial(build_radial, "noh.py", "L1_rho"), 2,
            dict(quick=(12, 16), default=(12, 16, 24, 36, 50, 70), full=(12, 16, 24, 36, 50, 70, 100))),
    "sedov": (functools.partial(build_radial, "sedov.py", "L1_rho_bins"), 2,  # 104: PySPH's N (the peer's size)
              dict(quick=(24, 32), default=(24, 32, 48, 64, 104, 160), full=(24, 32, 48, 64, 104, 160, 224))),
}


def run_sedov3d(n_side, method, *, reps=3, quiet_wait=0.0):
    """Time per step of the 3D Sedov blast (scenes/sedov.py geometry=spherical: cubic, h = 1.2 dx) at n_side^3
    particles after two warm-up steps (every kernel compiled): median and best of `reps` steps."""
    import taichi as ti
    from ..core.simulation import Simulation
    sc, t0 = _scene("sedov.py"), time.perf_counter()
    cfg = sc.resolve([("geometry", "spherical"), ("n", n_side)])
    sim = Simulation(cfg, sc.initial_state(cfg), method=method)
    for _ in range(2):
        sim.step(sim.dt)
    ti.sync()
    setup, (la, pre), probe = time.perf_counter() - t0, machine_load(quiet_wait=quiet_wait), load_probe()
    t_step = timed(lambda: sim.step(sim.dt), reps, ti.sync)
    med = float(np.median(t_step))
    return dict(kind="sedov3d", method=method, n=sim.n, n_param=n_side, reps=reps, setup_s=setup, step_s=med,
                step_best_s=min(t_step), particle_steps_per_s=sim.n / med, pairs=sim.count_pairs(), loadavg=la,
                pre_busy=pre, during_busy=probe(), step_all_s=t_step)


# ---------------------------------------------------------------------------------------------- worker
def run_point(problem, method, n, *, repeats=3, cap_s=8.0, quiet_wait=0.0):
    """One sweep point in the running Taichi runtime: errors (problems.md §4), timings and loads. Stops after
    `repeats` runs, or once the runs so far solved for more than `cap_s` seconds (noted in the record)."""
    import taichi as ti
    from ..errors import TisphError
    from ..core.simulation import Simulation
    build, dim, _ = PROBLEMS[problem]
    cfg, init, errors, source = build(n)
    rec = dict(kind="point", problem=problem, method=method, n_param=n, dim=dim, source=source, t_end=cfg.t_end)
    t0 = time.perf_counter()
    sim = Simulation(cfg, init, method=method)
    ti.sync()
    construct, snap, pairs0, runs, state = time.perf_counter() - t0, sim.snapshot(), sim.count_pairs(), [], None
    try:
        while len(runs) < repeats and sum(x["solve_s"] for x in runs) <= cap_s:
            if runs:
                sim.restore(snap)
            la, pre = machine_load(quiet_wait=quiet_wait)
            probe, ta = load_probe(), time.perf_counter()
            sim.step(min(sim.dt, cfg.t_end))
            ti.sync()
            tb = time.perf_counter()
            sim.run(cfg.t_end)
            ti.sync()
            runs.append(dict(step1_s=tb - ta, solve_s=time.perf_counter() - tb, loadavg=la, pre_busy=pre,
                             during_busy=probe()))
            if state is None:
                state, steps, pairs1 = sim.state(), sim.steps, sim.count_pairs()
            else:  # a restored run must repeat the first exactly (the step is deterministic)
                rec["repeat_identical"] = rec.get("repeat_identical", True) and sim.steps == steps and bool(
                    np.array_equal(sim.state()["rho"], state["rho"]))
    except TisphError as exc:  # SimulationFailure (physics.md §10) or a step limit: recorded, no accuracy figure
        return dict(rec, n=sim.n, failure=str(exc), setup_s=construct, runs=runs)
    solve, pairs = float(np.median([x["solve_s"] for x in runs])), 0.5 * (pairs0 + pairs1)
    return dict(rec, n=sim.n, steps=steps, setup_s=construct + runs[0]["step1_s"], construct_s=construct,
                solve_s=solve, solve_all_s=[x["solve_s"] for x in runs], repeats=len(runs),
                note="" if len(runs) >= repeats else f"{len(runs)} run(s): solve > {cap_s:g} s",
                particle_steps_per_s=sim.n * (steps - 1) / solve, pairs_mean=pairs,
                pairs_per_s=2.0 * pairs * (steps - 1) / solve, failure="",
                loadavg=float(np.median([x["loadavg"] for x in runs])), pre_busy=max(x["pre_busy"] for x in runs),
                during_busy=float(np.median([x["during_busy"] for x in runs])), runs=runs, **errors(state))


def run_scaling(n_target, method, *, quiet_wait=0.0):
    """The whole 2D implosion step (quarter box, n_side^2 ~ n_target) just after t = 0 (two warm-up steps), and
    the density and force passes alone; ti.sync() after each; `reps` of each, median and best."""
    import taichi as ti
    from ..core.simulation import Simulation
    sc = _scene("implosion.py")
    cfg = sc.resolve([("n", int(round(np.sqrt(n_target))))])
    t0 = time.perf_counter()
    sim = Simulation(cfg, sc.initial_state(cfg), method=method)
    sim.step(sim.dt)
    sim.step(sim.dt)  # the second warm-up step: every kernel of a step compiled
    ti.sync()
    setup, reps = time.perf_counter() - t0, int(np.clip(1e6 / sim.n, 3, 10))
    (la, pre), probe = machine_load(quiet_wait=quiet_wait), load_probe()

    t_step, pairs = timed(lambda: sim.step(sim.dt), reps, ti.sync), sim.count_pairs()
    t_den, t_for = timed(lambda: sim.passes.density(sim.reals, sim.ghosts), reps, ti.sync), \
        timed(lambda: sim.passes.force(sim.reals, sim.ghosts), reps, ti.sync)
    med = lambda ts: float(np.median(ts))  # noqa: E731
    return dict(kind="scaling", method=method, n=sim.n, reps=reps, setup_s=setup, pairs=pairs, step_s=med(t_step),
                step_best_s=min(t_step), particle_steps_per_s=sim.n / med(t_step), density_s=min(t_den),
                force_s=min(t_for), density_pairs_per_s=pairs / min(t_den), force_pairs_per_s=pairs / min(t_for),
                density_pairs_per_s_med=pairs / med(t_den), force_pairs_per_s_med=pairs / med(t_for), loadavg=la,
                pre_busy=pre, during_busy=probe(), step_all_s=t_step)


def worker(plan_path):
    """Child process: one (backend, precision); prints one JSON line per task as it finishes."""
    from .. import backend
    plan = json.loads(Path(plan_path).read_text())
    info = backend.init(plan["backend"], plan["fp"])
    import taichi as ti
    tag = dict(backend=info["arch"], fp=info["fp"], fast_math=info["fast_math"],
               threads=ti.lang.impl.current_cfg().cpu_max_num_threads if info["arch"] == "cpu" else None)
    for task in plan["tasks"]:
        try:
            if task["kind"] == "point":
                rec = run_point(task["problem"], task["method"], task["n"], repeats=plan["repeats"],
                                cap_s=plan["cap_s"], quiet_wait=plan["quiet_wait"])
            elif task["kind"] == "sedov3d":
                rec = run_sedov3d(task["n"], task["method"], quiet_wait=plan["quiet_wait"])
            else:
                rec = run_scaling(task["n"], task["method"], quiet_wait=plan["quiet_wait"])
        except Exception as exc:  # one broken task must not lose the others: recorded with its message
            rec = dict(task, failure=f"{type(exc).__name__}: {exc}")
        print(json.dumps(dict(rec, **tag), default=float), flush=True)


# ---------------------------------------------------------------------------------------------- plans
# riemann-paper equals riemann in 1D (methods/riemann.py): outside --full, 1D runs it at the smallest size only, to
# check that. Vulkan (lavapipe) is 3-5x slower than ti.cpu, collapsing at N = 1e6 (docs/performance.md §5):
# outside --full a subset ("gpu") and no scaling. The default runs f32 on 2 methods.
_ALL, _SCALING = ("classic", "riemann", "riemann-muscl", "riemann-paper"), (1e4, 3e4, 1e5, 3e5, 1e6)
_PEER_2D = dict(noh=("mpm", "adke", "gsph"), sedov=("mpm", "psph", "tsph"))  # PySPH's schemes, at the plan's sizes
PLANS = {
    "quick": dict(sizes="quick", fps=("f64",), m1d=_ALL[:3], m2d=_ALL[:3], paper_1d=0, repeats=3, cap_s=1.0,
                  gpu=dict(problems=(), methods=(), n_sizes=0, cap_s=0.0), scaling={"f64": ((3e3, 1e4), _ALL[1:2])},
                  peer=dict(schemes=("mpm",), sizes=(63,), repeats=1), sedov3d=(20, _ALL[1:2]),
                  peer_2d=dict(noh=("mpm",), sedov=("mpm",))),
    "default": dict(sizes="default", fps=("f64", "f32"), m1d=_ALL[:3], m2d=_ALL, paper_1d=1, repeats=3, cap_s=6.0,
                    f32_methods=_ALL[:3],
                    gpu=dict(problems=("mg83", "implosion"), methods=("riemann",), n_sizes=3, cap_s=3.0),
                    scaling={"f64": (_SCALING, _ALL[:2]), "f32": (_SCALING, _ALL[1:2])},
                    peer=dict(schemes=("adke", "mpm", "gsph"), sizes=(63, 153, 360, 864), repeats=1),
                    sedov3d=(47, _ALL[:3]), peer_2d=_PEER_2D),
    "full": dict(sizes="full", fps=("f64", "f32"), m1d=_ALL, m2d=_ALL, paper_1d=0, repeats=3, cap_s=30.0,
                 gpu=dict(problems=("mg83", "sod", "tube2d", "implosion"), methods=_ALL, n_sizes=99, cap_s=20.0),
                 scaling={fp: (_SCALING, _ALL) for fp in ("f64", "f32")},
                 peer=dict(schemes=("adke", "mpm", "gsph"), sizes=(63, 153, 360, 864, 2052), repeats=3),
                 sedov3d=(47, _ALL), peer_2d=_PEER_2D),
}


def tasks_for(plan, backend, fp, problems, methods=None):
    """The task list of one (backend, precision) subprocess."""
    gpu, tasks = backend != "cpu", []
    for name in problems:
        _, dim, sizes = PROBLEMS[name]
        if gpu and name not in plan["gpu"]["problems"]:
            continue
        ms = tuple(methods or (plan["gpu"]["methods"] if gpu else plan["m1d"] if dim == 1 else plan["m2d"]))
        for k, n in enumerate(sizes[plan["sizes"]][:plan["gpu"]["n_sizes"] if gpu else None]):
            extra = ("riemann-paper",) if dim == 1 and k < plan["paper_1d"] and "riemann-paper" not in ms else ()
            tasks += [dict(kind="point", problem=name, method=m, n=n) for m in (ms if gpu else ms + extra)
                      if gpu or fp != "f32" or m in plan.get("f32_methods", ms)]
    ns, ms = plan["scaling"].get(fp, ((), ())) if backend == "cpu" else ((), ())
    tasks += [dict(kind="scaling", n=int(n), method=m) for n in ns for m in ms]
    if backend == "cpu" and fp == "f64" and "sedov" in problems and plan.get("sedov3d"):
        n3, ms3 = plan["sedov3d"]
        tasks += [dict(kind="sedov3d", n=n3, method=m) for m in (methods or ms3)]
    return tasks


# ---------------------------------------------------------------------------------------------- orchestration
def detect_backends(names):
    """arch -> 'ok' or the reason it did not start (backend.init in a subprocess: never a silent fallback)."""
    out = {}
    for arch in names:
        r = subprocess.run([sys.executable, "-c", f"from tisph import backend; backend.init({arch!r}, 'f32')"],
                           capture_output=True, text=True)
        out[arch] = "ok" if r.returncode == 0 else (r.stderr.strip().splitlines() or ["failed"])[-1][-200:]
    return out


def _progress(r, backend, fp, t0):
    res = (r["failure"][:100] if r.get("failure") else f"{'3D sedov ' if r['kind'] == 'sedov3d' else ''}step "
           f"N={r['n']}: {r['step_s'] * 1e3:.3g} ms"
           if r["kind"] != "point" else f"{r['problem']} N={r['n']}: L1(rho) {r['L1_rho']:.4g}, solve "
           f"{r['solve_s']:.3g} s x{r['repeats']}")
    print(f"  [{time.perf_counter() - t0:5.0f} s] {backend} {fp} {r.get('method')} {res} (loadavg "
          f"{r.get('loadavg', float('nan')):.1f}, others {r.get('pre_busy', float('nan')):.2f})", file=sys.stderr,
          flush=True)


def run_group(backend, fp, tasks, plan, timeout):
    """One (backend, precision) in its own process; returns its records (a crash or a timeout is a record)."""
    cap = plan["gpu"]["cap_s"] if backend != "cpu" else plan["cap_s"]
    with tempfile.TemporaryDirectory(prefix="tisph_bench_") as tmp:
        (Path(tmp) / "plan.json").write_text(json.dumps(dict(backend=backend, fp=fp, tasks=tasks, cap_s=cap,
                                                              repeats=plan["repeats"], quiet_wait=plan["quiet_wait"])))
        with open(Path(tmp) / "stderr.txt", "w") as err:  # a file, not a pipe: a chatty child never blocks
            proc = subprocess.Popen([sys.executable, "-m", "tisph.studies.bench", "--worker", str(Path(tmp) / "plan.json")],
                                    stdout=subprocess.PIPE, stderr=err, text=True)
            timer, rows, t0 = threading.Timer(timeout, proc.kill), [], time.perf_counter()
            timer.start()
            for line in proc.stdout:
                if line.startswith("{"):
                    rows.append(json.loads(line))
                    _progress(rows[-1], backend, fp, t0)
            timer.cancel()
        if proc.wait() != 0 and len(rows) < len(tasks):
            why = (f"timed out after {timeout:.0f} s" if time.perf_counter() - t0 >= timeout else
                   ((Path(tmp) / "stderr.txt").read_text().strip().splitlines() or ["?"])[-1][-200:])
            rows.append(dict(kind="skipped", backend=backend, fp=fp, reason=f"worker stopped after {len(rows)} of "
                             f"{len(tasks)} tasks: {why}"))
    return rows


# ---------------------------------------------------------------------------------------------- command line
def main(argv=None):
    from .. import backend
    from ..physics import methods
    ap = argparse.ArgumentParser(prog="python -m tisph.studies.bench", description=__doc__.split("\n")[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--quick", action="store_true", help="1-2 min: cpu f64, 2-3 small sizes, classic + riemann")
    g.add_argument("--full", action="store_true", help="every method, backend and size (about an hour)")
    ap.add_argument("--problems", nargs="*", default=list(PROBLEMS), choices=list(PROBLEMS))
    ap.add_argument("--methods", nargs="+", choices=list(methods.METHODS), help="override the plan's methods")
    ap.add_argument("--backends", nargs="+", default=list(backend.ARCHS), choices=list(backend.ARCHS))
    ap.add_argument("--fp", nargs="+", default=None, choices=["f64", "f32"], help="override the plan's precisions")
    ap.add_argument("--no-peer", action="store_true", help="leave PySPH out even where it is installed")
    ap.add_argument("--no-scaling", action="store_true", help="leave out the step-time / pass-throughput runs")
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per (backend, precision) process")
    ap.add_argument("--quiet-wait", type=float, default=0.0, help="before each run, wait up to this many seconds "
                    "for other processes to use < 15 %% of the cores (the load is recorded either way)")
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--charts-only", action="store_true", help="redraw charts and tables from OUT/results.json")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        return worker(a.worker)
    from .bench_report import write_all
    from .pysph_peer import peer_rows
    if a.charts_only:
        return write_all(a.out, json.loads((Path(a.out) / "results.json").read_text()))
    name = "quick" if a.quick else "full" if a.full else "default"
    plan = dict(PLANS[name], quiet_wait=a.quiet_wait, **({"scaling": {}} if a.no_scaling else {}))
    t_start, started, status = time.perf_counter(), time.strftime("%Y-%m-%d %H:%M:%S"), detect_backends(a.backends)
    print(f"tisph.studies.bench, {name} plan: backends {status}; machine load {machine_load()}", file=sys.stderr, flush=True)
    rows = []
    for arch, fp in ((arch, fp) for arch in a.backends for fp in a.fp or plan["fps"]):
        tasks = tasks_for(plan, arch, fp, a.problems, a.methods)
        if status[arch] != "ok":
            rows.append(dict(kind="skipped", backend=arch, fp=fp, reason=status[arch]))
        elif tasks:
            rows += run_group(arch, fp, tasks, plan, a.timeout)
    rows += peer_rows(plan, a.problems, a.no_peer, PROBLEMS)
    from ..output.writers import git_revision, package_versions
    rows.append(dict(kind="info", what="run", plan=name, started=started, wall_s=time.perf_counter() - t_start,
                     backends=status, versions=package_versions(), git=git_revision(), cpus=os.cpu_count(),
                     command="python -m tisph.studies.bench " + " ".join(sys.argv[1:] if argv is None else argv)))
    return write_all(a.out, rows)


if __name__ == "__main__":
    main()
