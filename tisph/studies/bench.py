"""Accuracy against speed (issue 5): a sweep of methods, resolutions, precisions and backends, and the peer.
Problems with exact answers and PySPH's Sod, Noh, Sedov; results, charts and tables under runs/bench/ (or --out;
bench_report writes them).

Problems (PROBLEMS, tisph/studies/bench_problems.py): mg83, sod, tube2d, implosion (the diagonal at t = 0.05),
implosion-box (the whole quarter box at t = 0.2 against a grid reference), noh and sedov. Per point:
`setup_s` = Simulation() + first step (the compiles); `solve_s` = median over runs of steps 2..end (a repeat
restores the t = 0 snapshot: no compiling); particle-steps/s = N (steps - 1)/solve_s; pairs/s = 2 passes x
mean(pairs at t = 0 and at the end) x (steps - 1)/solve_s; loadavg and others' share of the cores (0.25 s,
tisph.studies.load) before each run. Each (backend, precision) runs in its own subprocess; a backend that
does not start is skipped, never replaced. With sedov, cpu f64 also times 3D Sedov steps at 47^3 = 103823 particles
(run_sedov3d). The peer column: PySPH's own sod, noh, sedov at the same N and end time (studies/pysph_peer.py).

    python -m tisph.studies.bench     # default sweep (15-20 min on 2 shared cores); --quick 1-2 min; --full ~1 h
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from . import run_dir
from .bench_problems import PROBLEMS, scene_named, task_label, use_grid_cache
from .load import load_probe, machine_load, timed

OUT = run_dir("bench")


def run_sedov3d(n_side, method, *, reps=3, quiet_wait=0.0):
    """Time per step of the 3D Sedov blast (scenes/sedov.py geometry=spherical: cubic, h = 1.2 dx) at n_side^3
    particles after two warm-up steps (every kernel compiled): median and best of `reps` steps."""
    import taichi as ti
    from ..core.simulation import Simulation
    sc, t0 = scene_named("sedov.py"), time.perf_counter()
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
    getattr(errors, "prepare", lambda: None)()  # a reference the errors need (a grid) is made before the clock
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
    sc = scene_named("implosion.py")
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
    if plan.get("grid_cache"):
        use_grid_cache(plan["grid_cache"])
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
    res = (r["failure"][:100] if r.get("failure") else f"{r['step_s'] * 1e3:.3g} ms" if r["kind"] != "point" else
           f"L1(rho) {r['L1_rho']:.4g}, solve {r['solve_s']:.3g} s x{r['repeats']}")
    res = f"{task_label(r)}: {res}"
    print(f"  [{time.perf_counter() - t0:5.0f} s] {backend} {fp} {r.get('method')} {res} (loadavg "
          f"{r.get('loadavg', float('nan')):.1f}, others {r.get('pre_busy', float('nan')):.2f})", file=sys.stderr,
          flush=True)


TASKS_PER_WORKER = 40  # a Simulation makes ~5 Taichi field trees, and a process holds at most 512 (backend.py)


def run_group(backend, fp, tasks, plan, timeout, out=None):
    """One (backend, precision) in worker processes of at most TASKS_PER_WORKER tasks each (a long-lived Taichi
    process runs out of field trees: the default plan's cpu f64 worker died at its 99th task); returns their
    records (a crash or a timeout is a record, and the later workers still run). The implosion's grid reference
    is kept in `out` (the bench's --out)."""
    rows = []
    for k in range(0, len(tasks), TASKS_PER_WORKER):
        rows += _run_worker(backend, fp, tasks[k:k + TASKS_PER_WORKER], plan, timeout, out)
    return rows


def _run_worker(backend, fp, tasks, plan, timeout, out):
    cap = plan["gpu"]["cap_s"] if backend != "cpu" else plan["cap_s"]
    with tempfile.TemporaryDirectory(prefix="tisph_bench_") as tmp:
        (Path(tmp) / "plan.json").write_text(json.dumps(dict(backend=backend, fp=fp, tasks=tasks, cap_s=cap,
                                                              repeats=plan["repeats"], quiet_wait=plan["quiet_wait"],
                                                              grid_cache=str(out) if out else None)))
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
        rc = proc.wait()
        if rc != 0 and len(rows) < len(tasks):
            last = ((Path(tmp) / "stderr.txt").read_text().strip().splitlines() or ["?"])[-1][-200:]
            why = (f"timed out after {timeout:.0f} s" if time.perf_counter() - t0 >= timeout else
                   f"exit status {rc}{' (signal %d)' % -rc if rc < 0 else ''}, its last line: {last}")
            rows.append(dict(kind="skipped", backend=backend, fp=fp, reason=f"worker stopped after {len(rows)} of "
                             f"{len(tasks)} tasks (from {task_label(tasks[len(rows)])} "
                             f"{tasks[len(rows)].get('method')}): {why}"))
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
            rows += run_group(arch, fp, tasks, plan, a.timeout, a.out)
    rows += peer_rows(plan, a.problems, a.no_peer, PROBLEMS)
    from ..output.writers import git_revision, package_versions
    rows.append(dict(kind="info", what="run", plan=name, started=started, wall_s=time.perf_counter() - t_start,
                     backends=status, versions=package_versions(), git=git_revision(), cpus=os.cpu_count(),
                     command="python -m tisph.studies.bench " + " ".join(sys.argv[1:] if argv is None else argv)))
    return write_all(a.out, rows)


if __name__ == "__main__":
    main()
