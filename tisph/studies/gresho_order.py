"""`python -m tisph.studies.gresho_order`: the order of accuracy of each method on the Gresho-Chan vortex.

Every (method, n) pair runs scenes/gresho.py (n x n particles in the walled box [-0.5, 0.5]^2, problems.md §5)
to --t-end in a fresh subprocess (one backend.init per process, so runs cannot disturb each other), through
tisph.core.simulation.Simulation directly (no frames, snapshots or CSV). Recorded per run:

  L1_vphi, L1_vr, Linf_vphi, L1_p   the scene's error_norms at t_end (mean over the particles with r < 0.5)
  steps, wall_s                     time steps and wall time of the stepping (set-up and compilation apart)
  particle_steps_per_s              N steps / wall_s
  energy_drift, symmetry            |E(t_end) - E(0)| / E(0); the quarter-turn defect of the scene
Per method: the observed order p of L1(v_phi) ~ n^-p fitted over all given n (tisph.analysis.metrics.fit_order),
and the local order between consecutive n, log(e_k / e_k+1) / log(n_k+1 / n_k); also the fitted orders of the
parts of L1(v_phi) that the scene's error_norms gives: its shares within 0.05 of the profile's kinks (r = 0.2,
0.4) and away from them, and the error of the azimuthally averaged profile and the particle scatter about it
(what caps the order, docs/second_order.md S14). A failed run (physics.md §10)
is recorded with its message and left out of the fit. Outputs under --out (default runs/gresho): results.json,
results.md (the table, also printed).

    python -m tisph.studies.gresho_order                                   # n = 32 64 128 256, every method
    python -m tisph.studies.gresho_order --n 32 64 --methods classic riemann
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from . import isolated

OUT = Path("runs/gresho")
DEFAULT_N = (32, 64, 128, 256)
TAG = "GRESHO_RESULT "  # the worker's result line on stdout


# ---------------------------------------------------------------- one run (in the worker process)
def run_one(method, n, t_end, sets=()):
    """One run of scenes/gresho.py in this process's Taichi runtime; returns the result row."""
    import taichi as ti
    from ..core.simulation import Simulation
    from ..errors import TisphError
    from ..scene import SCENES_DIR, load_scene
    scene = load_scene(SCENES_DIR / "gresho.py")
    cfg = scene.resolve([("n", n), ("t_end", t_end), *sets])
    init = scene.initial_state(cfg)
    row = dict(method=method, n=n, N=len(init.m), t_end=cfg.t_end, status="completed", failure=None)
    t0 = time.perf_counter()
    sim = Simulation(cfg, init, method=method)
    ti.sync()
    e0 = sim.totals()["energy"]
    row["setup_s"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    try:
        sim.run(cfg.t_end)
    except TisphError as exc:  # SimulationFailure or the step limit: recorded, no error norm
        row.update(status="failed", failure=str(exc))
    ti.sync()
    wall = time.perf_counter() - t1
    row.update(t_reached=sim.t, steps=sim.steps, wall_s=wall,
               particle_steps_per_s=sim.n * sim.steps / wall if wall > 0 else float("nan"))
    if row["status"] == "completed":
        st = sim.state()
        row.update(scene.hook("error_norms", "the order study")(cfg, st))
        row.update(energy_drift=abs(sim.totals()["energy"] - e0) / abs(e0),
                   symmetry=scene.hook("symmetry_error")(st))
    return row


def worker(task_json):
    """Child process: backend.init once, one run, one result line (TAG + JSON) on stdout."""
    from .. import backend
    task = json.loads(task_json)
    info = backend.init(task["arch"], task["fp"], threads=task.get("threads"))
    try:
        row = run_one(task["method"], task["n"], task["t_end"], [tuple(s) for s in task.get("sets", ())])
    except Exception as exc:  # a broken run must not lose the sweep: reported with its message
        row = dict(method=task["method"], n=task["n"], status="error", failure=f"{type(exc).__name__}: {exc}")
    row.update(backend=info["arch"], fp=info["fp"])
    isolated.emit(TAG, row)


def launch(task, timeout):
    """Run one task in a fresh interpreter; returns its row (an 'error' row if it died or timed out)."""
    return isolated.launch("tisph.studies.gresho_order", TAG, task, timeout)


# ---------------------------------------------------------------- orders and the table
def orders(rows, key="L1_vphi"):
    """method -> dict(n=[...], err=[...], fitted=p over all completed n (None if < 2), local=[p_k ...])."""
    from ..analysis.metrics import fit_order
    out = {}
    for method in dict.fromkeys(r["method"] for r in rows):
        ok = sorted((r["n"], r[key]) for r in rows
                    if r["method"] == method and r["status"] == "completed" and r.get(key, 0) > 0)
        n, err = [a for a, _ in ok], [b for _, b in ok]
        local = [float(np.log(err[k] / err[k + 1]) / np.log(n[k + 1] / n[k])) for k in range(len(n) - 1)]
        out[method] = dict(n=n, err=err, fitted=fit_order(n, err) if len(n) >= 2 else None, local=local)
    return out


def _f(x, fmt):
    return "—" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, fmt)


# the scene's splits of L1(v_phi) (scenes/gresho.py error_norms): its share away from / near the kinks, and the
# error of the azimuthally averaged profile / the particle scatter about it
SHARES = {"L1_vphi_smooth": "away from the kinks", "L1_vphi_kinks": "near the kinks",
          "L1_vphi_mean": "azimuthal mean", "L1_vphi_scatter": "scatter"}


def table(rows, fits, header, shares=None):
    """The Markdown report: one row per run, then the fitted order per method, and of each part of L1(v_phi)
    in SHARES (`shares`: key -> orders(rows, key); "—" where not given)."""
    shares = shares or {}
    lines = [header, "", "| method | n | N | steps | wall [s] | particle-steps/s | L1(v_φ) | local order | "
             "L∞(v_φ) | L1(v_r) | energy drift | status |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (list(fits).index(r["method"]) if r["method"] in fits else 99, r["n"])):
        fit = fits.get(r["method"], dict(n=[], local=[]))
        k = fit["n"].index(r["n"]) if r["n"] in fit["n"] else -1
        local = fit["local"][k - 1] if k >= 1 else None
        status = r["status"] if r["status"] == "completed" else f"{r['status']}: {r.get('failure')}"
        lines.append(f"| {r['method']} | {r['n']} | {r.get('N', '—')} | {r.get('steps', '—')} | "
                     f"{_f(r.get('wall_s'), '.1f')} | {_f(r.get('particle_steps_per_s'), '.3g')} | "
                     f"{_f(r.get('L1_vphi'), '.4g')} | {_f(local, '.2f')} | {_f(r.get('Linf_vphi'), '.3g')} | "
                     f"{_f(r.get('L1_vr'), '.3g')} | {_f(r.get('energy_drift'), '.2g')} | {status} |")
    lines += ["", "| method | fitted order of L1(v_φ) | " + " | ".join(SHARES.values()) + " | over n |",
              "|---" * (len(SHARES) + 3) + "|"]
    for method, fit in fits.items():
        span = f"{fit['n'][0]}–{fit['n'][-1]} ({len(fit['n'])} points)" if fit["n"] else "—"
        part = [_f(shares[k].get(method, {}).get("fitted"), ".2f") if k in shares else "—" for k in SHARES]
        lines.append(f"| {method} | {_f(fit['fitted'], '.2f')} | " + " | ".join(part) + f" | {span} |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- command line
def main(argv=None):
    from ..physics.methods import METHODS
    ap = argparse.ArgumentParser(prog="python -m tisph.studies.gresho_order", description=__doc__.split("\n")[0])
    ap.add_argument("--n", nargs="+", type=int, default=list(DEFAULT_N), help="particles per side")
    ap.add_argument("--methods", nargs="+", default=list(METHODS), choices=list(METHODS))
    ap.add_argument("--t-end", type=float, default=1.0)
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--arch", default="cpu", choices=("cpu", "vulkan", "cuda"))
    ap.add_argument("--fp", default="f64", choices=("f64", "f32"))
    ap.add_argument("--threads", type=int, default=None, help="CPU threads per run (Taichi's default: all)")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="scene overrides (e.g. h_factor=1.5)")
    ap.add_argument("--timeout", type=float, default=7200.0, help="seconds per run")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once, each in its own process, the cores shared "
                    "(default 1: one after another; their wall times are then each a share of the machine)")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        return worker(a.worker)
    if any(n < 2 for n in a.n) or a.t_end <= 0:
        ap.error("--n needs values >= 2 and --t-end > 0")
    sets = [s.split("=", 1) for s in a.set]
    if any(len(s) != 2 for s in sets):
        ap.error("--set takes KEY=VALUE")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if not (out / ".gitignore").exists():  # run outputs stay untracked wherever --out points
        (out / ".gitignore").write_text("*\n")
    if a.jobs < 1:
        ap.error("--jobs >= 1")
    started, t_start = time.strftime("%Y-%m-%d %H:%M:%S"), time.perf_counter()
    tasks = [dict(method=method, n=n, t_end=a.t_end, arch=a.arch, fp=a.fp, threads=a.threads, sets=sets)
             for method in a.methods for n in sorted(set(a.n))]
    done = {}
    for k, row in isolated.launch_all("tisph.studies.gresho_order", TAG, tasks, a.timeout, a.jobs):
        row["jobs"] = a.jobs  # > 1: the wall time is that of a run sharing the machine
        done[k] = row
        msg = (f"L1(v_phi) = {row['L1_vphi']:.4g}, {row['steps']} steps, {row['wall_s']:.1f} s"
               if row["status"] == "completed" else f"{row['status']}: {row.get('failure')}")
        print(f"gresho {tasks[k]['method']:>14s} n = {tasks[k]['n']:4d}: {msg}", file=sys.stderr, flush=True)
    rows = [done[i] for i in sorted(done)]
    fits = orders(rows)
    shares = {k: orders(rows, k) for k in SHARES}
    from ..output.writers import git_revision, package_versions, write_json
    command = "python -m tisph.studies.gresho_order " + " ".join(sys.argv[1:] if argv is None else argv)
    header = (f"# Gresho-Chan vortex: L1(v_φ) at t = {a.t_end:g} ({a.arch} {a.fp}; {started})\n\n"
              f"`{command.strip()}`")
    md = table(rows, fits, header, shares)
    write_json(out / "results.json", dict(command=command.strip(), started=started, arch=a.arch, fp=a.fp,
                                          t_end=a.t_end, sets=sets, wall_s=time.perf_counter() - t_start,
                                          versions=package_versions(), git=git_revision(), runs=rows,
                                          orders=fits, share_orders=shares))
    (out / "results.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
