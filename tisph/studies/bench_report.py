"""What tisph.studies.bench compares and reports: Pareto fronts, fits, ratios, tables, the files and charts.

Files under OUT (runs/bench/ unless --out): results.json (every record, per-run timings and loads),
points.csv, scaling.csv, summary.md (tables, ratios, targets, load) and the charts accuracy_vs_time,
convergence, step_scaling, pass_throughput (PNG, drawn by tisph.render.charts). Fronts: metrics.pareto_front;
fits: metrics.fit_order.
"""
import json
import math
from pathlib import Path

import numpy as np

from ..analysis.metrics import fit_order, pareto_front
from ..output.tables import markdown_table, write_csv
from ..render import charts
from .bench_problems import task_label
from .load import TARGETS

TITLES = {"mg83": "MG83 tube, 1D, t = 0.2", "sod": "Sod, 1D, t = 0.2", "tube2d": "MG83 tube, planar 2D, t = 0.2",
          "implosion": "implosion diagonal, 2D, t = 0.05",
          "implosion-box": "implosion, whole box, 2D, t = 0.2 (grid 301²)", "noh": "Noh, 2D, t = 0.6 (L1 ρ over r < 0.4)",
          "sedov": "Sedov, 2D, t = 0.1 (L1 ρ in shells, r < 1.2 R)"}
COMBOS = (("cpu", "f64"), ("cpu", "f32"), ("vulkan", "f64"), ("vulkan", "f32"))  # solve-time columns of the table


# ---------------------------------------------------------------------------------------------- charts
def _ok(rows, **match):
    """Records with an accuracy figure and timing, matching every key=value given."""
    return [r for r in rows if r.get("kind") in ("point", "peer") and not r.get("failure") and "L1_rho" in r
            and all(r.get(k) == v for k, v in match.items())]


def _series(rows, key="L1_rho"):
    """(N, value) arrays sorted by N."""
    return tuple(np.array([r[k] for r in sorted(rows, key=lambda r: r["n"])], float) for k in ("n", key))


def convergence_orders(rows):
    """(problem, method) -> {rho, p, v: order} from the cpu f64 points (PySPH: its own points), fitted in the
    linear resolution N^(1/dim): err ~ dx^p."""
    out = {}
    for prob in TITLES:
        for method in sorted({r["method"] for r in _ok(rows, problem=prob)}):
            rs = _ok(rows, problem=prob, method=method, backend="cpu", fp="f64")
            if len(rs) >= 2:
                out[(prob, method)] = {q: fit_order(_series(rs, f"L1_{q}")[0] ** (1.0 / rs[0]["dim"]),
                                                    _series(rs, f"L1_{q}")[1]) for q in ("rho", "p", "v")}
    return out


def _panels(rows, per_method):
    """[(title, {method: per_method(problem, method, its records)})] over the problems with points; a method
    for which per_method returns None is left out of its panel."""
    out = []
    for prob in (p for p in TITLES if _ok(rows, problem=p)):
        methods = {m: per_method(prob, m, _ok(rows, problem=prob, method=m))
                   for m in sorted({r["method"] for r in _ok(rows, problem=prob)})}
        out.append((TITLES[prob], {m: v for m, v in methods.items() if v is not None}))
    return out


FIELDS = {"rho": "ρ", "p": "p", "v": "v"}  # the L1 errors every point records (L1_rho, L1_p, L1_v)


def chart_accuracy_vs_time(rows, path, field="rho"):
    """L1 of `field` (rho, p or v) against solve wall time per problem and method (PySPH's schemes too), marker =
    backend/precision, the Pareto front of each method over all its points."""
    key = f"L1_{field}"

    def points(prob, method, rs):
        rs = [r for r in rs if key in r]
        if not rs:
            return None
        by = {bf: ([r["solve_s"] for r in rs if (r["backend"], r["fp"]) == bf],
                   [r[key] for r in rs if (r["backend"], r["fp"]) == bf]) for bf in charts.MARKERS}
        return {k: v for k, v in by.items() if v[0]}, pareto_front((r["solve_s"], r[key]) for r in rs)
    charts.accuracy_vs_time(_panels(rows, points), path, "markers: o cpu f64, □ cpu f32, △ vulkan f64, "
                            "▽ vulkan f32 (PySPH: cpu, 1 thread); lines: Pareto front of each method",
                            ylabel=f"L1({FIELDS[field]})")


def chart_convergence(rows, path, orders):
    """L1(rho) against N (cpu f64; PySPH its own), with the fitted order p (err ~ dx^p) per method."""
    def curve(prob, method, rs):
        p, rs = orders.get((prob, method), {}).get("rho"), [r for r in rs if (r["backend"], r["fp"]) == ("cpu", "f64")]
        return (*_series(rs), method + (p and f": p = {p:.2f}" or "")) if rs else None
    charts.convergence(_panels(rows, curve), path)


def scaling_slopes(scal):
    """(method, fp) -> fitted slope of time per step against N (-fit_order of t_step vs N)."""
    out = {}
    for key in sorted({(r["method"], r["fp"]) for r in scal}):
        rs = [r for r in scal if (r["method"], r["fp"]) == key]
        if len(rs) >= 2:
            out[key] = -fit_order(*_series(rs, "step_s"))
    return out


def chart_step_scaling(scal, path, slopes):
    curves = [(method, fp, *_series([r for r in scal if (r["method"], r["fp"]) == (method, fp)], "step_s"),
               f"{method} {fp}: slope {slope:.2f}") for (method, fp), slope in slopes.items()]
    reference = None
    if slopes:
        n = np.array(sorted({r["n"] for r in scal}), float)
        reference = (n, min(r["step_s"] for r in scal if r["n"] == n[0]) * n / n[0])
    charts.step_scaling(curves, path, reference)


def chart_pass_throughput(scal, path):
    groups = []
    for fp in ("f64", "f32"):
        rs = [r for r in scal if r["fp"] == fp]
        if rs:
            methods = sorted({r["method"] for r in rs})  # the density pass is the same for every method
            groups.append((fp, {m: _series([r for r in rs if r["method"] == m], "force_pairs_per_s") for m in methods},
                           _series([r for r in rs if r["method"] == methods[0]], "density_pairs_per_s"),
                           TARGETS[fp]["force_target"]))
    charts.pass_throughput(groups, path)


# ---------------------------------------------------------------------------------------------- ratios
def _ref(rows, **match):
    """n_param -> record, cpu f64 (PySPH records are cpu f64 too)."""
    return {r["n_param"]: r for r in _ok(rows, backend="cpu", fp="f64", **match)}


def _equal_n(a, b, key="L1_rho"):
    """Median over common sizes (those where both record L1 `key`) of a/b for solve time and that L1, with the
    sizes."""
    common = sorted(n for n in set(a) & set(b) if key in a[n] and key in b[n])
    if not common:
        return None
    t = [a[n]["solve_s"] / b[n]["solve_s"] for n in common]
    e = [a[n][key] / b[n][key] for n in common]
    return dict(n=[a[n]["n"] for n in common], time=float(np.median(t)), l1=float(np.median(e)), time_all=t, l1_all=e)


def time_at_error(points, err):
    """Solve time needed to reach L1 = err along the Pareto front of (time, L1) points (log-log interpolation);
    None outside the front's error range."""
    front = pareto_front(points)
    if not front:
        return None
    t, e = np.log([p[0] for p in front]), np.log([p[1] for p in front])
    if not e.min() <= math.log(err) <= e.max():
        return None
    return float(np.exp(np.interp(math.log(err), e[::-1], t[::-1])))


def _equal_error(a, b, key="L1_rho"):
    """Time ratio a/b at the geometric middle of the overlap of the two fronts' error ranges (in L1 `key`)."""
    pa, pb = ([(r["solve_s"], r[key]) for r in x.values() if key in r] for x in (a, b))
    fa, fb = pareto_front(pa), pareto_front(pb)
    if not fa or not fb:
        return None
    lo, hi = max(fa[-1][1], fb[-1][1]), min(fa[0][1], fb[0][1])  # a front's errors fall as its times grow
    if lo > hi:
        return dict(err=None, note=f"no common error range (ours {fa[-1][1]:.3g}..{fa[0][1]:.3g}, "
                                   f"peer {fb[-1][1]:.3g}..{fb[0][1]:.3g})")
    err = math.sqrt(lo * hi)
    return dict(err=err, time=time_at_error(pa, err) / time_at_error(pb, err))


def ratios(rows):
    out = dict(methods={}, peer={})
    for prob in TITLES:
        r = _equal_n(_ref(rows, problem=prob, method="riemann"), _ref(rows, problem=prob, method="classic"))
        if r:
            out["methods"][prob] = r
    for prob, scheme in sorted({(r["problem"], r["method"]) for r in rows if r.get("kind") == "peer"}):
        b = _ref(rows, problem=prob, method=scheme)
        for ours in ("riemann", "classic", "riemann-muscl"):
            a = _ref(rows, problem=prob, method=ours)
            if a and b:
                out["peer"][(prob, ours, scheme)] = dict(equal_n=_equal_n(a, b), equal_error=_equal_error(a, b))
    return out


def against_classic(rows):
    """{(problem, method): {field: (L1 ratio at equal N (median over N), time ratio at equal L1)}} of every method
    against classic, per field rho, p, v (cpu f64): where a method's Pareto front lies below classic's for each
    quantity, the time ratio at equal error is below 1."""
    out = {}
    for prob in TITLES:
        base = _ref(rows, problem=prob, method="classic")
        if not base:
            continue
        for method in sorted({r["method"] for r in _ok(rows, problem=prob, kind="point")} - {"classic"}):
            a = _ref(rows, problem=prob, method=method)
            row = {}
            for field in FIELDS:
                en = _equal_n(a, base, f"L1_{field}")
                if en:
                    ee = _equal_error(a, base, f"L1_{field}")
                    row[field] = (en["l1"], ee["time"] if ee and ee.get("err") else None)
            if row:
                out[(prob, method)] = row
    return out


def radial_table(rows):
    """Noh and Sedov: the scenes' own metrics per method and size (cpu f64; PySPH's schemes beside)."""
    keys = (("rho_core", ".2f"), ("shock_radius_error", "+.3f"), ("rho_peak_ratio", ".2f"), ("energy_error", ".1e"))
    body = [[r["problem"], r["method"], r["n"], r["steps"], _f(r["L1_rho"], ".4f"), *(_f(r.get(k), f) for k, f in keys),
             _f(r["solve_s"]), _f(r["particle_steps_per_s"])]
            for prob in ("noh", "sedov") for r in sorted(_ok(rows, problem=prob, backend="cpu", fp="f64"),
                                                        key=lambda r: (r["method"], r["n"]))]
    fails = [[r["problem"], r["method"], r.get("n", r["n_param"]), "-", f"failed: {r['failure'][:90]}"] + ["-"] * 6
             for r in rows if r.get("kind") in ("point", "peer") and r.get("problem") in ("noh", "sedov")
             and r.get("failure") and r.get("fp") == "f64"]
    return markdown_table(["problem", "method", "N", "steps", "L1 ρ", "ρ core (16)", "shock r err", "peak/ρs",
                           "energy err", "solve s", "particle-steps/s"], body + fails)


# ---------------------------------------------------------------------------------------------- tables, files
def _f(v, spec=".3g"):
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, spec)


def measured_table(rows):
    """One line per (problem, method, size): accuracy and timings of cpu f64, solve times of the others."""
    keys = sorted({(r["problem"], r["method"], r["n_param"]) for r in _ok(rows)},
                  key=lambda k: (list(TITLES).index(k[0]), k[1], k[2]))
    body = []
    for prob, method, n in keys:
        by = {(r["backend"], r["fp"]): r for r in _ok(rows, problem=prob, method=method, n_param=n)}
        r = by.get(("cpu", "f64")) or next(iter(by.values()))
        body.append([prob, method, r["n"], r["steps"], *(_f(r[f"L1_{q}"], ".4f") for q in ("rho", "p", "v")),
                     f"{_f(r.get('blip_over'), '+.3f')}/{_f(r.get('blip_under'), '+.3f')}"]
                    + [_f(by[k]["solve_s"]) if k in by else "-" for k in COMBOS]
                    + [_f(r.get("setup_s"), ".2f"), _f(r["particle_steps_per_s"]), _f(r.get("pairs_per_s")),
                       f"{r['repeats']}{'*' if r.get('note') else ''}",
                       f"{_f(r.get('loadavg'), '.1f')} / {_f(r.get('pre_busy'), '.2f')}"])
    return "\n".join(markdown_table(["problem", "method", "N", "steps", "L1 ρ", "L1 p", "L1 v", "blip +/−",
                             "solve s cpu f64", "cpu f32", "vulkan f64", "vulkan f32", "setup s", "particle-steps/s",
                             "pairs/s", "runs", "loadavg / others"], body))


def summary(rows, orders, slopes, rat):
    scal = [r for r in rows if r.get("kind") == "scaling" and not r.get("failure")]
    info = next((r for r in rows if r.get("kind") == "info" and r.get("what") == "run"), {})
    timed = [r for r in rows if r.get("kind") in ("point", "peer", "scaling", "sedov3d") and "loadavg" in r]
    la, busy = [r["loadavg"] for r in timed] or [float("nan")], [r["pre_busy"] for r in timed] or [float("nan")]
    out = [f"# tisph.studies.bench results ({info.get('plan', '?')} plan, {info.get('started', '?')}, "
           f"{_f(info.get('wall_s', float('nan')) / 60, '.1f')} min)", "",
           f"Command: `{info.get('command', 'python -m tisph.studies.bench')}`; git {info.get('git')}; backends "
           f"{info.get('backends')}; set-ups {dict((r['problem'], r['source']) for r in _ok(rows) if 'source' in r)}.",
           "",
           f"Machine load over the timed runs: 1-min loadavg median {np.median(la):.2f} (max {max(la):.2f}) on "
           f"{info.get('cpus', '?')} cores; other processes' share of the cores just before a run: median "
           f"{np.median(busy):.2f}, max {max(busy):.2f}.", ""]
    for r in rows:
        if r.get("kind") == "skipped":
            out.append(f"- skipped {r['backend']} {r['fp']}: {r['reason']}")
        elif r.get("failure") and r.get("kind") in ("point", "peer", "scaling", "sedov3d"):
            out.append(f"- failed {r.get('backend')} {r.get('fp')} {task_label(r)} {r.get('method')}: "
                       f"{r['failure'][:160]}")
    out += ["", "## Measured points", "", measured_table(rows), "",
            "`*`: fewer runs than planned (solve time over the cap); solve = median of the runs.", "",
            "## Convergence orders (err ~ dx^p, dx ~ N^(-1/dim), cpu f64)", ""]
    out += markdown_table(["problem", "method", "p(ρ)", "p(p)", "p(v)"],
                  [[*k, *(f"{v[q]:.2f}" for q in ("rho", "p", "v"))] for k, v in orders.items()])
    out += ["", "## riemann / classic at equal N (cpu f64; median over N)", ""]
    out += markdown_table(["problem", "solve time ratio", "L1(ρ) ratio", "per N (time; L1)"],
                  [[prob, f"{r['time']:.2f}", f"{r['l1']:.2f}", ", ".join(
                      f"{n}: {t:.2f}; {e:.2f}" for n, t, e in zip(r["n"], r["time_all"], r["l1_all"]))]
                   for prob, r in rat["methods"].items()])
    out += ["", "## Each method against classic, per quantity (cpu f64)", "",
            "L1 ratio at equal N (median over N) and solve-time ratio at equal L1 (read off the two Pareto fronts at "
            "the geometric middle of their common error range): a time ratio below 1 puts the method's front below "
            "classic's for that quantity.", ""]
    out += markdown_table(["problem", "method", *(f"{h} {FIELDS[f]}" for f in FIELDS for h in ("L1 ratio", "time ratio"))],
                          [[prob, method, *(x for f in FIELDS for x in
                                           ((_f(r[f][0], ".2f"), _f(r[f][1], ".2f")) if f in r else ("-", "-")))]
                           for (prob, method), r in against_classic(rows).items()])
    out += ["", "## tisph / PySPH (tisph cpu f64, 2 threads; PySPH 1 thread)", ""]
    peer = []
    for (prob, ours, scheme), r in rat["peer"].items():
        en, ee = r["equal_n"], r["equal_error"] or {}
        peer.append([prob, ours, scheme, _f(en and en["time"], ".2f"), _f(en and en["l1"], ".2f"),
                     f"{ee['time']:.2f} at L1 = {ee['err']:.3g}" if ee.get("err") else ee.get("note", "-")])
    out += markdown_table(["problem", "tisph", "PySPH", "time ratio, equal N", "L1 ratio, equal N",
                           "time ratio at equal L1"], peer)
    out += ["", "## Noh and Sedov against their exact solutions (the scenes' metrics)", "", *radial_table(rows)]
    s3 = [r for r in rows if r.get("kind") == "sedov3d" and not r.get("failure")]
    out += ["", "## 3D Sedov step (cpu f64, cubic kernel, h = 1.2 dx)", ""]
    out += markdown_table(["method", "N", "ms/step (median)", "ns per particle-step", "particle-steps/s",
                           "loadavg / others"],
                          [[r["method"], r["n"], f"{r['step_s'] * 1e3:.4g}", f"{r['step_s'] / r['n'] * 1e9:.4g}",
                            f"{r['particle_steps_per_s']:.3g}", f"{r['loadavg']:.1f} / {r['pre_busy']:.2f}"] for r in s3])
    out += ["", "## Whole 2D implosion step and passes (cpu; best of k for the passes)", ""]
    out += markdown_table(["method", "fp", "N", "ms/step (median)", "particle-steps/s", "density pairs/s", "force pairs/s",
                   "loadavg / others"],
                  [[r["method"], r["fp"], r["n"], f"{r['step_s'] * 1e3:.3g}", f"{r['particle_steps_per_s']:.3g}",
                    f"{r['density_pairs_per_s']:.3g}", f"{r['force_pairs_per_s']:.3g}",
                    f"{r['loadavg']:.1f} / {r['pre_busy']:.2f}"]
                   for r in sorted(scal, key=lambda r: (r["method"], r["fp"], r["n"]))])
    big = [r for r in scal if r["fp"] == "f64" and r["n"] >= 1e5]
    out += ["", "Time per step against N, fitted slope (target 1.0 ± 0.1): " +
            ", ".join(f"{m} {fp} {s:.2f}" for (m, fp), s in slopes.items()), "",
            "Particle-steps/s at N ≥ 1e5, f64 (target ≥ 2e6): " +
            ", ".join(f"{r['method']} N={r['n']}: {r['particle_steps_per_s']:.3g}" for r in big)]
    return "\n".join(out) + "\n"


def _flat(r):
    return {k: v for k, v in r.items() if not isinstance(v, (list, dict))}


def write_all(out, rows):
    """Every file and chart of the bench under `out`; prints the summary; returns the summary text."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(rows, indent=1, default=float))
    pts = [_flat(r) for r in rows if r.get("kind") in ("point", "peer")]
    scal = [r for r in rows if r.get("kind") == "scaling" and not r.get("failure")]
    write_csv(out / "points.csv", pts)
    write_csv(out / "scaling.csv", [_flat(r) for r in scal])
    orders, slopes, rat = convergence_orders(rows), scaling_slopes(scal), ratios(rows)
    chart_accuracy_vs_time(rows, out / "accuracy_vs_time.png")
    chart_accuracy_vs_time(rows, out / "accuracy_vs_time_p.png", field="p")
    chart_convergence(rows, out / "convergence.png", orders)
    chart_step_scaling(scal, out / "step_scaling.png", slopes)
    chart_pass_throughput(scal, out / "pass_throughput.png")
    text = summary(rows, orders, slopes, rat)
    (out / "summary.md").write_text(text)
    print(text)
    return text
