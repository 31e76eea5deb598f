"""`python -m tisph.studies.implosion_resolution`: the implosion at the resolutions users choose (issue 11).

Every (method, n) pair runs scenes/implosion.py (quarter box, the scene's defaults otherwise) in a fresh
subprocess (one backend.init per process), through tisph.core.simulation.Simulation directly. Recorded per run
at every output time t_k = every, 2 every, ... <= t_end:

  closest        the closest pair of particles / dx (Simulation.closest_pair): particle clumping shows here
  closest_at     that pair's midpoint (x, y), and closest_local its distance in the two particles' local mean
                 spacings (m/rho)^(1/2): a close approach in compressed gas stays near its spacing, a pair forming
                 goes to 0 in it
  symmetry       the scene's x <-> y mirror error (max |q_i - q_mirror(i)| / max |q|, rho and p)
and at the end: steps, wall_s (stepping only), particle_steps_per_s, energy_drift, status (a failed run,
physics.md §10, is recorded with its message).

Self-convergence: at the checkpoint times (0.1, 0.6 where reached) the particles' density and pressure are
averaged on a G x G grid of cells over the box (volume-weighted: rho_cell = sum m / sum m/rho, p_cell =
sum (m/rho) p / sum m/rho), the same cells for every n. L1 of each run against the finest run of the same
method that reached that time is the mean |q_cell - q_cell,finest| over cells; the observed order between
consecutive coarser n is log(e_k / e_k+1) / log(n_k+1 / n_k). Outputs under --out (default
runs/implosion_resolution): results.json, results.md (also printed), resolution.png (the chart).

    python -m tisph.studies.implosion_resolution                      # n = 81 161 321, four methods, t = 0.6
    python -m tisph.studies.implosion_resolution --n 81 161 321 --short 321:0.1   # n >= 321 only to t = 0.1
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from . import isolated

OUT = Path("runs/implosion_resolution")
DEFAULT_N = (81, 161, 321)
DEFAULT_METHODS = ("classic", "riemann", "riemann-paper", "riemann-muscl")
CHECKPOINTS = (0.1, 0.6)
CELLS = 30        # cells per side of the comparison grid (0.01 wide: 2.7 dx at n = 81, 10.7 dx at n = 321)
TAG = "RESOLUTION_RESULT "


def binned(state, lo, hi, cells=CELLS):
    """(rho_cell, p_cell), each (cells, cells), volume-weighted cell averages of the particles; NaN where a
    cell holds no particle."""
    x, m, rho, p = (np.asarray(state[k], float) for k in ("x", "m", "rho", "p"))
    vol = m / rho
    k = np.clip(((x - lo) / (hi - lo) * cells).astype(int), 0, cells - 1)
    flat = k[:, 0] * cells + k[:, 1]
    sums = [np.bincount(flat, weights=w, minlength=cells * cells) for w in (m, vol, vol * p)]
    with np.errstate(invalid="ignore", divide="ignore"):
        rho_c, p_c = sums[0] / sums[1], sums[2] / sums[1]
    return rho_c.reshape(cells, cells), p_c.reshape(cells, cells)


def closest_pair_indices(x, d, rel=1e-9):
    """(i, j) of a pair of points of x (N x dim) at distance <= d (1 + rel), the one nearest to each other if d is
    the closest distance (Simulation.closest_pair), or None: a sweep along axis 0 of the points sorted there, one
    vectorised comparison per rank offset until every pair that far apart in x is farther than d."""
    x = np.asarray(x, float)
    order = np.argsort(x[:, 0], kind="stable")
    xs = x[order]
    reach = d * (1.0 + rel)
    best, pair = np.inf, None
    for k in range(1, len(xs)):
        gap = xs[k:, 0] - xs[:-k, 0]
        near = gap <= reach
        if not near.any():
            break
        r = np.sqrt(((xs[k:][near] - xs[:-k][near]) ** 2).sum(axis=1))
        m = int(np.argmin(r))
        if r[m] < best:
            a = np.flatnonzero(near)[m]
            best, pair = r[m], (int(order[a]), int(order[a + k]))
    return pair if best <= reach else None


# ---------------------------------------------------------------- one run (in the worker process)
def run_one(method, n, t_end, every, fields_path, sets=()):
    import taichi as ti
    from ..core.simulation import Simulation
    from ..errors import TisphError
    from ..scene import SCENES_DIR, load_scene
    scene = load_scene(SCENES_DIR / "implosion.py")
    cfg = scene.resolve([("n", n), ("t_end", t_end), *sets])
    init = scene.initial_state(cfg)
    lo, hi = np.asarray(cfg.box_lo, float), np.asarray(cfg.box_hi, float)
    dx = (hi[0] - lo[0]) / scene.module.geometry(cfg)[2]
    sym = scene.hook("symmetry_error")
    row = dict(method=method, n=n, N=len(init.m), t_end=t_end, kernel=cfg.kernel, status="completed",
               failure=None, times=[], closest=[], closest_at=[], closest_local=[], symmetry=[])
    sim = Simulation(cfg, init, method=method)
    ti.sync()
    e0, wall, fields = sim.totals()["energy"], 0.0, {}
    times = [round(every * k, 12) for k in range(1, int(round(t_end / every)) + 1)]
    for t in sorted(set(times) | {c for c in CHECKPOINTS if c <= t_end}):
        t1 = time.perf_counter()
        try:
            sim.run(t)
        except TisphError as exc:
            row.update(status="failed", failure=str(exc))
            break
        finally:
            ti.sync()
            wall += time.perf_counter() - t1
        st = sim.state()
        row["times"].append(t)
        d = sim.closest_pair()
        row["closest"].append(d / dx)
        pair = closest_pair_indices(st["x"], d) if np.isfinite(d) else None
        if pair is not None:  # where it is, and its distance in local mean spacings (m / rho)^(1/2) of the two
            i, j = pair
            loc = 0.5 * (np.sqrt(st["m"][i] / st["rho"][i]) + np.sqrt(st["m"][j] / st["rho"][j]))
            row["closest_at"].append([float(v) for v in 0.5 * (st["x"][i] + st["x"][j])])
            row["closest_local"].append(float(d / loc))
        else:
            row["closest_at"].append(None)
            row["closest_local"].append(None)
        row["symmetry"].append(float(sym(st)))
        if any(abs(t - c) < 1e-12 for c in CHECKPOINTS):
            fields[f"rho_{t:g}"], fields[f"p_{t:g}"] = binned(st, lo, hi)
    np.savez(fields_path, **fields)
    row.update(t_reached=sim.t, steps=sim.steps, wall_s=wall, dx=dx,
               particle_steps_per_s=sim.n * sim.steps / wall if wall > 0 else float("nan"),
               energy_drift=abs(sim.totals()["energy"] - e0) / abs(e0),
               closest_min=min(row["closest"], default=float("nan")),
               symmetry_max=max(row["symmetry"], default=float("nan")))
    return row


def worker(task_json):
    from .. import backend
    from ..core.sums import fast_math_for
    from ..scene import SCENES_DIR, load_scene
    task = json.loads(task_json)
    sums = load_scene(SCENES_DIR / "implosion.py").resolve([tuple(s) for s in task.get("sets", ())]).sums
    info = backend.init(task["arch"], task["fp"], threads=task.get("threads"), fast_math=fast_math_for(sums))
    try:
        row = run_one(task["method"], task["n"], task["t_end"], task["every"], task["fields"],
                      [tuple(s) for s in task.get("sets", ())])
    except Exception as exc:  # a broken run must not lose the sweep: reported with its message
        row = dict(method=task["method"], n=task["n"], status="error", failure=f"{type(exc).__name__}: {exc}")
    row.update(backend=info["arch"], fp=info["fp"])
    isolated.emit(TAG, row)


def launch(task, timeout):
    """Run one task in a fresh interpreter; returns its row (an 'error' row if it died or timed out)."""
    return isolated.launch("tisph.studies.implosion_resolution", TAG, task, timeout)


# ---------------------------------------------------------------- self-convergence and the table
def convergence(rows, out):
    """{method: {t: dict(n=[...], rho=[...], p=[...], ref=n_finest, order_rho=[...], order_p=[...])}}."""
    res = {}
    for method in dict.fromkeys(r["method"] for r in rows):
        runs = {r["n"]: np.load(out / f"fields_{method}_{r['n']}.npz") for r in rows
                if r["method"] == method and r["status"] != "error" and (out / f"fields_{method}_{r['n']}.npz").exists()}
        for t in CHECKPOINTS:
            have = sorted(n for n, f in runs.items() if f"rho_{t:g}" in f.files)
            if len(have) < 2:
                continue
            ref = have[-1]
            entry = dict(n=have[:-1], ref=ref, rho=[], p=[])
            for n in have[:-1]:
                for q in ("rho", "p"):
                    a, b = runs[n][f"{q}_{t:g}"], runs[ref][f"{q}_{t:g}"]
                    ok = np.isfinite(a) & np.isfinite(b)
                    entry[q].append(float(np.abs(a[ok] - b[ok]).mean()))
            for q in ("rho", "p"):
                e, ns = entry[q], entry["n"]
                entry[f"order_{q}"] = [float(np.log(e[k] / e[k + 1]) / np.log(ns[k + 1] / ns[k]))
                                       for k in range(len(ns) - 1)]
            res.setdefault(method, {})[f"{t:g}"] = entry
    return res


def _f(x, fmt):
    return "—" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, fmt)


def table(rows, conv, header):
    lines = [header, "", "| method | n | N | t reached | steps | wall [s] | particle-steps/s | closest pair / dx "
             "(min over t) | at t | where (x, y), / local spacing | symmetry (max) | energy drift | status |",
             "|---|" * 1 + "---|" * 12]
    for r in rows:
        at, where = "", "—"
        if r.get("closest"):
            k = int(np.argmin(r["closest"]))
            at = f"{r['times'][k]:g}"
            if r.get("closest_at") and r["closest_at"][k] is not None:  # recorded since the fifteenth session
                where = f"({r['closest_at'][k][0]:.3f}, {r['closest_at'][k][1]:.3f}), {r['closest_local'][k]:.2f}"
        status = r["status"] if r["status"] == "completed" else f"{r['status']}: {r.get('failure')}"
        lines.append(f"| {r['method']} | {r['n']} | {r.get('N', '—')} | {_f(r.get('t_reached'), '.3g')} | "
                     f"{r.get('steps', '—')} | {_f(r.get('wall_s'), '.1f')} | "
                     f"{_f(r.get('particle_steps_per_s'), '.3g')} | {_f(r.get('closest_min'), '.3f')} | {at} | {where} | "
                     f"{_f(r.get('symmetry_max'), '.1e')} | {_f(r.get('energy_drift'), '.1e')} | {status} |")
    lines += ["", "Self-convergence against the finest run of each method (L1 over the cells; order between "
              "consecutive n):", "", "| method | t | reference n | n | L1(ρ) | L1(p) | order ρ | order p |",
              "|---|---|---|---|---|---|---|---|"]
    for method, by_t in conv.items():
        for t, e in by_t.items():
            for k, n in enumerate(e["n"]):
                o_r = e["order_rho"][k - 1] if k >= 1 else None
                o_p = e["order_p"][k - 1] if k >= 1 else None
                lines.append(f"| {method} | {t} | {e['ref']} | {n} | {e['rho'][k]:.4g} | {e['p'][k]:.4g} | "
                             f"{_f(o_r, '.2f')} | {_f(o_p, '.2f')} |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- command line
def main(argv=None):
    from ..physics.methods import METHODS
    ap = argparse.ArgumentParser(prog="python -m tisph.studies.implosion_resolution",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--n", nargs="+", type=int, default=list(DEFAULT_N), help="particles per side")
    ap.add_argument("--methods", nargs="+", default=list(DEFAULT_METHODS), choices=list(METHODS))
    ap.add_argument("--t-end", type=float, default=0.6)
    ap.add_argument("--every", type=float, default=0.05, help="output interval of the closest-pair record")
    ap.add_argument("--short", nargs="*", default=[], metavar="N:T",
                    help="runs with n >= N end at T (e.g. 321:0.1: the finest only to the first checkpoint)")
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--arch", default="cpu", choices=("cpu", "vulkan", "cuda"))
    ap.add_argument("--fp", default="f64", choices=("f64", "f32"))
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--jobs", type=int, default=1, help="runs at once, each in its own process, the cores shared "
                    "(default 1: one after another; their wall times are then each a share of the machine)")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="scene overrides (kernel=gaussian)")
    ap.add_argument("--timeout", type=float, default=14400.0, help="seconds per run")
    ap.add_argument("--report", action="store_true", help="only rebuild the table and chart from results.json")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        return worker(a.worker)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if not (out / ".gitignore").exists():
        (out / ".gitignore").write_text("*\n")
    command = "python -m tisph.studies.implosion_resolution " + " ".join(sys.argv[1:] if argv is None else argv)
    if a.report:
        saved = json.loads((out / "results.json").read_text())
        rows, started, command = saved["runs"], saved["started"], saved["command"]
    else:
        sets = [s.split("=", 1) for s in a.set]
        if any(len(s) != 2 for s in sets) or any(n < 3 for n in a.n) or a.t_end <= 0 or a.every <= 0:
            ap.error("--n >= 3, --t-end > 0, --every > 0, --set KEY=VALUE")
        short = sorted((int(s.split(":")[0]), float(s.split(":")[1])) for s in a.short)
        if a.jobs < 1:
            ap.error("--jobs >= 1")
        started, tasks = time.strftime("%Y-%m-%d %H:%M:%S"), []
        for n in sorted(set(a.n)):
            t_end = min([t for m, t in short if n >= m] + [a.t_end])
            for method in a.methods:
                tasks.append(dict(method=method, n=n, t_end=t_end, every=a.every, arch=a.arch, fp=a.fp,
                                  threads=a.threads, sets=sets, fields=str(out / f"fields_{method}_{n}.npz")))
        done = {}
        from ..output.writers import write_json
        for k, row in isolated.launch_all("tisph.studies.implosion_resolution", TAG, tasks, a.timeout, a.jobs):
            row["jobs"] = a.jobs  # > 1: the wall time is that of a run sharing the machine
            done[k] = row
            rows = [done[i] for i in sorted(done)]
            task = tasks[k]
            msg = (f"closest {row['closest_min']:.3f} dx, symmetry {row['symmetry_max']:.1e}, "
                   f"{row['steps']} steps, {row['wall_s']:.1f} s" if row["status"] != "error"
                   else f"error: {row.get('failure')}")
            print(f"implosion {task['method']:>14s} n = {task['n']:4d} to t = {task['t_end']:g}: {msg}",
                  file=sys.stderr, flush=True)
            write_json(out / "results.json", dict(command=command.strip(), started=started, runs=rows))
        rows = [done[i] for i in sorted(done)]
    conv = convergence(rows, out)
    from ..output.writers import git_revision, package_versions, write_json
    write_json(out / "results.json", dict(command=command.strip(), started=started, versions=package_versions(),
                                          git=git_revision(), runs=rows, convergence=conv))
    md = table(rows, conv, f"# Implosion at resolution ({started})\n\n`{command.strip()}`")
    (out / "results.md").write_text(md)
    from ..render.charts import resolution_chart
    resolution_chart(rows, conv, out / "resolution.png")
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
