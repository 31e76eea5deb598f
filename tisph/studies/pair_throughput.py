"""Pair-interaction throughput of tisph's density and force passes (a benchmark, not a test).

Setup (docs/performance.md §2, with tisph's h): 2D, a jittered square lattice in the unit box
(n_side = round(sqrt(N)), dx = 1/n_side, jitter +-0.2 dx), h = 1.3 dx (constant), Gaussian kernel cut at 3h,
v uniform in +-0.1, u = 1 +- 5 %, rho = 1, gamma = 5/3, alpha = 1, beta = 2, no walls (or mirror walls with
--walls), ti.cpu with 2 threads (`backend.init("cpu", fp, threads=2)`).

Each (N, fp, method, walls) configuration runs in a fresh subprocess (ti.init resets everything): the script
calls itself with `--one ...` and collects one JSON line per configuration. In each one:
  * build Simulation(cfg, state, method) (the constructor primes: first compile of the step's kernels),
    then two warm-up steps with a tiny dt (the lattice stays put); the compile time is reported separately;
  * pairs = sim.count_pairs() (ordered pairs i != j inside the support, exact; reals and ghosts);
  * measure others' load on the 2 cores for 1 s (/proc/stat minus this process), read /proc/loadavg;
  * time sim.passes.density(...) and sim.passes.force(...) (each followed by ti.sync()), the neighbour
    rebuild sim._neighbours(), and a whole sim.step(dt): best and median of `reps` repetitions;
  * others' load during the timed section, /proc/loadavg after.

Pairs per second are ordered pairs / pass time. Targets (docs/performance.md, summary and §4; tisph.studies.load.TARGETS):
force >= 1.3e8 pairs/s (f64), >= 2.5e8 (f32); limit (hand-vectorised C) 2.0e8 / 3.2e8; straightforward
Taichi ~0.8e8. Density targets 1.8e8 / 3.5e8.

--ir: for one small configuration per (fp, method), start Taichi with TI_PRINT_KERNEL_LLVM_IR_OPTIMIZED=1 and
TI_OFFLINE_CACHE=0 in the environment (Taichi 1.7.4 reads every ti.init config key from TI_<KEY> when the key
is not passed to ti.init; tisph.backend.init passes neither, so no second ti.init is needed), then grep the
optimised IR of the density and force kernels for wide vector types and loop-vectoriser metadata.

Machine load: before each timed block the child waits (up to --quiet-wait s) for a 1 s window in which other
processes use < --quiet of the cores; a block during which they used more is repeated (up to --attempts) and
the quietest block is reported. Others' load = /proc/stat busy jiffies minus this process's CPU time.

Usage:
  python -m tisph.studies.pair_throughput                                   # 1e4 1e5 1e6, f64 f32, both methods
  python -m tisph.studies.pair_throughput --n 100000 --fp f64 --methods classic
  python -m tisph.studies.pair_throughput --n 10000 100000 --walls both     # without and with walls
  python -m tisph.studies.pair_throughput --n 1000000 --fp f32 --methods riemann --merge  # re-run one row
  python -m tisph.studies.pair_throughput --ir                              # vectorisation check only
Results: a Markdown table on stdout, all rows as JSON in runs/pair_throughput/pair_throughput.json (or --out).
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from . import run_dir
from ..output.tables import markdown_table
from .load import TARGETS, load_probe, loadavg, timed, wait_quiet

OUT = run_dir("pair_throughput") / "pair_throughput.json"


# ---------------------------------------------------------------------------------------------- the setup
def make_state(n_target, walls, seed=12345, jitter=0.2, hfac=1.3):
    from ..config import SimConfig
    from ..lattice import cell_centred
    from ..scene import InitialState
    rng = np.random.default_rng(seed)
    n_side = int(round(np.sqrt(n_target)))
    dx = 1.0 / n_side
    x = cell_centred((0.0, 0.0), (1.0, 1.0), n_side)[0][:, ::-1]  # row-major, x fastest (columns swapped)
    x = np.clip(x + rng.uniform(-jitter, jitter, x.shape) * dx, 1e-9, 1.0 - 1e-9)
    n = len(x)
    cfg = SimConfig(dim=2, box_lo=(0.0, 0.0), box_hi=(1.0, 1.0), walls=(walls, walls), gamma=5.0 / 3.0,
                    kernel="gaussian", h_mode="constant", alpha=1.0, beta=2.0, n=n_side)
    state = InitialState(x=x, v=rng.uniform(-0.1, 0.1, (n, 2)), m=np.full(n, dx * dx), rho=np.ones(n),
                         u=1.0 + rng.uniform(-0.05, 0.05, n), h=np.full(n, hfac * dx))
    return cfg, state, dx


def candidates_per_particle(sim):
    """Candidates (distance tests) per particle of the row loops: reals + ghosts in the 3 rows of 3 cells."""
    g = sim.grid
    x = sim.reals.x.to_numpy().astype(np.float64)
    lo = g.lo.to_numpy().astype(np.float64).reshape(-1)
    nc = g.ncell.to_numpy().astype(np.int64).reshape(-1)
    iw = float(g.inv_width.to_numpy())
    c = np.clip(np.floor((x - lo) * iw).astype(np.int64), 0, nc - 1)
    total = 0
    for start in (g.start.to_numpy().astype(np.int64), g.gstart.to_numpy().astype(np.int64)):
        x0 = np.maximum(c[:, 0] - 1, 0)
        x1 = np.minimum(c[:, 0] + 1, nc[0] - 1)
        for off in (-1, 0, 1):
            row = c[:, 1] + off
            ok = (row >= 0) & (row < nc[1])
            base = np.where(ok, row, 0) * nc[0]
            total += int(np.where(ok, start[base + x1 + 1] - start[base + x0], 0).sum())
    return total / len(x)


def run_one(a):
    """One configuration in this (fresh) process; prints one JSON line."""
    t_start = time.perf_counter()
    from .. import backend
    fm = {"default": None, "on": True, "off": False}[a.fast_math]
    info = backend.init("cpu", a.fp, threads=a.threads, fast_math=fm)
    import taichi as ti
    import tisph
    from ..core.simulation import Simulation
    cfg = ti.lang.impl.current_cfg()
    setup, state, dx = make_state(a.n, a.walls)
    n = len(state.m)
    h = 1.3 * dx
    dt = 1e-4 * h  # |v| ~ 0.1 and a ~ O(1): the lattice moves < 1e-5 dx per step
    t0 = time.perf_counter()
    sim = Simulation(setup, state, method=a.method)
    ti.sync()
    t_sim_init = time.perf_counter() - t0
    warm = []
    for _ in range(2):
        t0 = time.perf_counter()
        sim.step(dt)
        ti.sync()
        warm.append(time.perf_counter() - t0)
    row = dict(n=n, fp=a.fp, method=a.method, walls=bool(a.walls), threads=a.threads, kernel="gaussian",
               h_over_dx=1.3, arch=info["arch"], taichi=info["taichi"], fast_math=bool(cfg.fast_math),
               offline_cache=bool(cfg.offline_cache), tisph_path=str(Path(tisph.__file__).parent))
    if a.compile_only:
        # the pass kernels themselves (below 20 000 particles a fused step runs them inside its own kernels,
        # core/fused_step.py): the IR scan looks for these
        sim.passes.density(sim.reals, sim.ghosts)
        sim.passes.force(sim.reals, sim.ghosts)
        row.update(t_sim_init_s=t_sim_init, t_warm_steps_s=warm, pairs=int(sim.count_pairs()))
        print(json.dumps(row), flush=True)
        return
    # checksums after the two warm-up steps (before any timing), to compare code variants
    d = sim.reals.to_numpy(("rho", "a", "du", "vsig"))
    chk = dict(rho_mean=float(d["rho"].astype(np.float64).mean()),
               a_rms=float(np.sqrt((d["a"].astype(np.float64) ** 2).sum(axis=1).mean())),
               du_mean=float(d["du"].astype(np.float64).mean()),
               vsig_max=float(d["vsig"].astype(np.float64).max()))
    t0 = time.perf_counter()
    pairs = sim.count_pairs()
    t_count = time.perf_counter() - t0
    cand = candidates_per_particle(sim)
    reps = a.reps or int(np.clip(2e8 / max(pairs, 1), 5, 20))
    P, R, G = sim.passes, sim.reals, sim.ghosts

    # Timed blocks: before each, wait (up to --quiet-wait s) for a second in which other processes use less
    # than --quiet of the cores; a block during which others used more is repeated (up to --attempts
    # blocks) and the quietest block is reported.
    blocks = []
    for _ in range(max(a.attempts, 1)):
        waited, pre_busy = wait_quiet(a.quiet, a.quiet_wait, window=1.0)
        load0 = loadavg()
        during = load_probe()
        # round-robin over the repetitions (density, force, neighbour rebuild, whole step), so that a burst of
        # someone else's load hits every measurement alike and the best-of picks the quiet moments for each
        t_den, t_for, t_nb, t_step = [], [], [], []
        for _ in range(reps):
            t_den += timed(lambda: P.density(R, G), 1, ti.sync)
            t_for += timed(lambda: P.force(R, G), 1, ti.sync)
            t_nb += timed(sim._neighbours, 1, ti.sync)
            t_step += timed(lambda: sim.step(dt), 1, ti.sync)  # rebuilds and re-evaluates: consistent again
        blocks.append(dict(t_den=t_den, t_for=t_for, t_nb=t_nb, t_step=t_step, pre_busy=pre_busy,
                           during_busy=during(), load0=load0, load1=loadavg(), waited=waited))
        if blocks[-1]["during_busy"] < a.quiet:
            break
    blk = min(blocks, key=lambda b: b["during_busy"])
    t_den, t_for, t_nb, t_step = blk["t_den"], blk["t_for"], blk["t_nb"], blk["t_step"]
    pre_busy, during_busy, load0, load1 = blk["pre_busy"], blk["during_busy"], blk["load0"], blk["load1"]

    best = lambda ts: float(min(ts))  # noqa: E731
    med = lambda ts: float(np.median(ts))  # noqa: E731
    tgt = TARGETS[a.fp]
    step_best = best(t_step)
    row.update(
        n_ghosts=int(sim.n_ghosts), pairs=int(pairs), nb_per_particle=pairs / n, cand_per_particle=cand,
        cand_per_pair=cand * n / max(pairs, 1), reps=reps,
        t_density_ms_min=1e3 * best(t_den), t_density_ms_med=1e3 * med(t_den),
        t_force_ms_min=1e3 * best(t_for), t_force_ms_med=1e3 * med(t_for),
        t_neigh_ms_min=1e3 * best(t_nb), t_neigh_ms_med=1e3 * med(t_nb),
        t_step_ms_min=1e3 * step_best, t_step_ms_med=1e3 * med(t_step),
        density_Mpairs_s=pairs / best(t_den) / 1e6, density_Mpairs_s_med=pairs / med(t_den) / 1e6,
        force_Mpairs_s=pairs / best(t_for) / 1e6, force_Mpairs_s_med=pairs / med(t_for) / 1e6,
        particle_steps_s=n / step_best, particle_steps_s_med=n / med(t_step),
        force_target_Mpairs_s=tgt["force_target"] / 1e6, force_limit_Mpairs_s=tgt["force_limit"] / 1e6,
        density_target_Mpairs_s=tgt["density_target"] / 1e6,
        force_vs_target=pairs / best(t_for) / tgt["force_target"],
        density_vs_target=pairs / best(t_den) / tgt["density_target"],
        t_sim_init_s=t_sim_init, t_warm_steps_s=warm, t_count_pairs_s=t_count,
        # Simulation() primes (first compile of density/force/neighbours/...), the first step compiles the
        # integrator kernels: compile ~ init + first step - 2 steady steps
        compile_s=max(t_sim_init + warm[0] - 2.0 * step_best, 0.0),
        pre_busy=pre_busy, during_busy=during_busy, loadavg_before=load0, loadavg_after=load1,
        t_density_ms_all=[1e3 * t for t in t_den], t_force_ms_all=[1e3 * t for t in t_for],
        t_step_ms_all=[1e3 * t for t in t_step],
        quiet_waited_s=blk["waited"], blocks=len(blocks), blocks_during_busy=[b["during_busy"] for b in blocks],
        t_total_s=time.perf_counter() - t_start, check=chk)
    print(json.dumps(row), flush=True)


# ---------------------------------------------------------------------------------------------- IR check
WIDE = {"f64": ("2 x double", "4 x double", "8 x double"), "f32": ("4 x float", "8 x float", "16 x float")}


def ir_scan(folder, fp):
    """Per kernel (density, force, count_pairs): counts of vector types and loop-vectoriser markers."""
    out = {}
    for path in sorted(Path(folder).glob("*.ll")):
        text = path.read_text(errors="replace")
        m = re.search(r"define\s+void\s+@([A-Za-z_]\w*?)_c\d+_\d+_kernel", text)
        if not m or m.group(1) not in ("density", "force", "count_pairs"):
            continue
        name = m.group(1)
        calls = sorted(set(re.findall(r"call [^@]*@([A-Za-z_][\w.]*)\(", text)))
        calls = [c for c in calls if not c.startswith(("llvm.", "function_body", "cpu_parallel"))
                 or c.startswith(("llvm.exp", "llvm.pow", "llvm.log"))]
        rec = {f"<{w}>": text.count(f"<{w}>") for w in WIDE[fp]}
        rec.update(
            # one "vector.body" block per loop that LLVM's loop vectoriser widened (the metadata node
            # llvm.loop.isvectorized is shared between loops, so it is no count)
            vector_loops=len(re.findall(r"^vector\.body\d*:", text, flags=re.M)),
            loops=len(re.findall(r"!llvm\.loop !", text)),
            vector_reduce=len(re.findall(r"@llvm\.vector\.reduce\.\w+\.v\d+", text)) // 2 or
            len(re.findall(r"llvm\.vector\.reduce", text)),
            # gathers mean the loop's loads are strided (one cache line per lane): AoS field layout
            gathers=len(re.findall(r"= call <\d+ x \w+> @llvm\.masked\.gather", text)),
            wide_loads=len(re.findall(r"load <\d+ x (?:double|float)>", text)),
            vector_fdiv=len(re.findall(r"fdiv (?:fast |reassoc |nnan |ninf |nsz |arcp |contract |afn )*<\d+ x",
                                       text)),
            scalar_fdiv=len(re.findall(r"fdiv (?:fast |reassoc |nnan |ninf |nsz |arcp |contract |afn )*(?:double|"
                                       r"float) ", text)),
            fast_flags=bool(re.search(r"fadd (?:fast|reassoc)", text)),
            external_calls=calls, file=path.name, lines=text.count("\n"))
        widest = [w for w in WIDE[fp][1:] if rec[f"<{w}>"] > 0]
        rec["vectorised"] = bool(rec["vector_loops"] > 0 and widest)
        out[name] = rec
    return out


def _child_env():
    """The environment of a child run: this process's, with the tisph it imported first on the path (a child
    runs in a temporary directory, and may measure a copy of tisph given by PYTHONPATH)."""
    import tisph
    root = str(Path(tisph.__file__).resolve().parents[1])
    return dict(os.environ, PYTHONPATH=os.pathsep.join([root] + [p for p in [os.environ.get("PYTHONPATH")] if p]))


def run_ir(a):
    rows = []
    n = min(a.n) if a.n else 10000
    n = min(n, 10000)
    for fp in a.fp:
        for method in a.methods:
            with tempfile.TemporaryDirectory(prefix="tisph_ir_") as tmp:
                env = dict(_child_env(), TI_PRINT_KERNEL_LLVM_IR_OPTIMIZED="1", TI_OFFLINE_CACHE="0")
                cmd = [sys.executable, "-m", __spec__.name, "--one", "--compile-only", "--n", str(n),
                       "--fp", fp, "--methods", method, "--threads", str(a.threads), "--fast-math", a.fast_math]
                res = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True, timeout=600)
                if res.returncode != 0:
                    print(res.stderr[-3000:], file=sys.stderr)
                    raise SystemExit(f"IR run failed: {' '.join(cmd)}")
                scan = ir_scan(tmp, fp)
                if a.keep_ir:
                    keep = Path(a.keep_ir) / f"{fp}_{method}"
                    keep.mkdir(parents=True, exist_ok=True)
                    for k in scan.values():
                        (keep / k["file"]).write_text((Path(tmp) / k["file"]).read_text())
            for kernel, rec in scan.items():
                rows.append(dict(fp=fp, method=method, kernel=kernel, n=n, **rec))
    print("\n| fp | method | kernel | vectorised loop | " + " | ".join(f"<{w}>" for w in ("narrow", "mid", "wide"))
          + " | gathers | wide loads | vector fdiv | scalar fdiv | fast-math flags | external calls |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        ws = WIDE[r["fp"]]
        print(f"| {r['fp']} | {r['method']} | {r['kernel']} | {'yes' if r['vectorised'] else 'no'} "
              f"({r['vector_loops']} of {r['loops']} loops) | " + " | ".join(f"{ws[i]}: {r[f'<{ws[i]}>']}" for i in range(3))
              + f" | {r['gathers']} | {r['wide_loads']} | {r['vector_fdiv']} | {r['scalar_fdiv']} | {'yes' if r['fast_flags'] else 'no'} | "
              f"{', '.join(r['external_calls']) or '-'} |")
    return rows


# ---------------------------------------------------------------------------------------------- driver
def table(rows):
    head = ["N", "fp", "method", "walls", "nb/particle", "density Mpairs/s best (med)", "density target",
            "force Mpairs/s best (med)", "force target (limit)", "force/target", "step ms best (med)", "neigh ms",
            "particle-steps/s", "compile s", "others' load pre / during", "loadavg before→after"]
    body = [[f"{r['n']:.0e}", r["fp"], r["method"], "yes" if r["walls"] else "no", f"{r['nb_per_particle']:.1f}",
             f"{r['density_Mpairs_s']:.0f} ({r['density_Mpairs_s_med']:.0f})", f"{r['density_target_Mpairs_s']:.0f}",
             f"{r['force_Mpairs_s']:.0f} ({r['force_Mpairs_s_med']:.0f})",
             f"{r['force_target_Mpairs_s']:.0f} ({r['force_limit_Mpairs_s']:.0f})", f"{r['force_vs_target']:.2f}",
             f"{r['t_step_ms_min']:.3g} ({r['t_step_ms_med']:.3g})", f"{r['t_neigh_ms_min']:.3g}",
             f"{r['particle_steps_s']:.3g}", f"{r['compile_s']:.1f}", f"{r['pre_busy']:.2f} / {r['during_busy']:.2f}",
             f"{r['loadavg_before']:.2f}→{r['loadavg_after']:.2f}"] for r in rows]
    return "\n".join(markdown_table(head, body))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--n", type=float, nargs="+", default=[1e4, 1e5, 1e6], help="particle counts (n_side^2)")
    p.add_argument("--fp", nargs="+", default=["f64", "f32"], choices=["f64", "f32"])
    p.add_argument("--methods", nargs="+", default=["classic", "riemann"])
    p.add_argument("--walls", default="no", choices=["no", "yes", "both"], help="mirror walls on all 4 sides")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--reps", type=int, default=0, help="timed repetitions (0: 5-20 by N)")
    p.add_argument("--fast-math", default="default", choices=["default", "on", "off"],
                   help="backend.init fast_math (default: tisph's own default, on for the CPU)")
    p.add_argument("--quiet-wait", type=float, default=30.0,
                   help="before each timed block wait up to this many seconds for others' load < --quiet")
    p.add_argument("--quiet", type=float, default=0.15, help="others' load (fraction of all cores) counted quiet")
    p.add_argument("--attempts", type=int, default=3, help="timed blocks at most, if others load the machine")
    p.add_argument("--cold", action="store_true", help="TI_OFFLINE_CACHE=0 in the children (cold compile times)")
    p.add_argument("--ir", action="store_true", help="only the LLVM IR vectorisation check (small N)")
    p.add_argument("--keep-ir", default=None, help="(--ir) copy the density/force .ll files into this folder")
    p.add_argument("--out", default=str(OUT), help=f"rows as JSON (default {OUT})")
    p.add_argument("--merge", action="store_true",
                   help="keep the rows already in --out for configurations not run now (re-run single ones)")
    p.add_argument("--one", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--compile-only", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    a.n = [int(round(v)) for v in a.n]

    if a.one:
        a.n, a.fp, a.method = a.n[0], a.fp[0], a.methods[0]
        a.walls = a.walls == "yes"
        return run_one(a)

    if a.ir:
        rows = run_ir(a)
        out = Path(a.out).with_name(Path(a.out).stem + "_ir.json")
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(rows, indent=1))
        print(f"\nIR scan written to {out}")
        return

    walls = {"no": [False], "yes": [True], "both": [False, True]}[a.walls]
    env = _child_env()
    if a.cold:
        env["TI_OFFLINE_CACHE"] = "0"
    rows = []
    for n in a.n:
        for fp in a.fp:
            for method in a.methods:
                for w in walls:
                    cmd = [sys.executable, "-m", __spec__.name, "--one", "--n", str(n), "--fp", fp,
                           "--methods", method, "--walls", "yes" if w else "no", "--threads", str(a.threads),
                           "--reps", str(a.reps), "--fast-math", a.fast_math, "--quiet", str(a.quiet),
                           "--quiet-wait", str(a.quiet_wait), "--attempts", str(a.attempts)]
                    t0 = time.perf_counter()
                    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800)
                    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("{")]
                    if res.returncode != 0 or not lines:
                        print(res.stdout[-2000:], res.stderr[-4000:], file=sys.stderr)
                        raise SystemExit(f"configuration failed: {' '.join(cmd)}")
                    r = json.loads(lines[-1])
                    rows.append(r)
                    print(f"N={r['n']:.0e} {fp} {method} walls={w}: density {r['density_Mpairs_s']:.0f}, force "
                          f"{r['force_Mpairs_s']:.0f} Mpairs/s (target {r['force_target_Mpairs_s']:.0f}), step "
                          f"{r['t_step_ms_min']:.3g} ms, others {r['pre_busy']:.2f}/{r['during_busy']:.2f} "
                          f"[{time.perf_counter() - t0:.0f} s]", file=sys.stderr, flush=True)
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if a.merge and out.exists():  # keep earlier rows of other configurations; replace those re-run now
        key = lambda r: (r["n"], r["fp"], r["method"], r["walls"])  # noqa: E731
        fresh = {key(r) for r in rows}
        rows = [r for r in json.loads(out.read_text()) if key(r) not in fresh] + rows
        rows.sort(key=lambda r: (r["n"], r["fp"] != "f64", r["method"], r["walls"]))
    out.write_text(json.dumps(rows, indent=1))
    print(table(rows))
    print(f"\nforce targets: >= 130 Mpairs/s f64, >= 250 f32 (limit 200 / 320; straightforward Taichi ~80). "
          f"Rows written to {out}")


if __name__ == "__main__":
    main()
