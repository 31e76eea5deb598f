"""The charts of the studies (tisph.studies.bench and tisph.studies.stability), drawn headless.

matplotlib `Figure` + `FigureCanvasAgg` as in render/mpl.py: no pyplot, no global backend, no figure registry
(docs/design.md rule 11). The functions take plain data (arrays, labels, the studies' record dicts with the
keys named in each docstring) and write one PNG each; what is selected, fitted or compared is the studies'.
"""
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

COLOURS = {"classic": "tab:blue", "riemann": "tab:red", "riemann-paper": "tab:orange", "pysph-adke": "tab:green",
           "pysph-mpm": "tab:purple", "pysph-gsph": "tab:brown", "riemann-acoustic": "tab:pink", "riemann-muscl": "black",
           "riemann-muscl-cg": "tab:grey", "pysph-psph": "tab:olive", "pysph-tsph": "tab:cyan"}
MARKERS = {("cpu", "f64"): "o", ("cpu", "f32"): "s", ("vulkan", "f64"): "^", ("vulkan", "f32"): "v",
           ("cuda", "f64"): "D", ("cuda", "f32"): "d"}
METHOD_STYLE = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange")  # stability: by method order
LINES = ("-", "--", ":", "-.", "-")  # riemann and riemann-paper coincide in 1D (physics.md §6): dashes show both
DRIFT_FLOOR = 1e-12  # drawn in place of smaller drifts (0 at t = 0), so that the log axes stay readable


def _figure(figsize, dpi):
    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


# ---------------------------------------------------------------------------------------------- bench
def _panels(n_panels, dpi=90):
    cols, rows = (1, 1) if n_panels == 1 else (2, -(-n_panels // 2))
    fig = _figure((6.4 if cols == 1 else 9.5, 4.4 if rows == 1 else 3.7 * rows), dpi)
    return fig, [fig.add_subplot(rows, cols, k + 1) for k in range(n_panels)]


def _save_log(fig, path, note="", **axes_set):
    """Log-log axes, legends, an optional caption under the panels, then the PNG."""
    for ax in fig.axes:
        ax.set(xscale="log", yscale="log", **axes_set)
        for axis, (lo, hi) in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
            if hi > (10 if axis is ax.xaxis else 30) * lo:  # else the minor labels are the only ones
                axis.set_minor_formatter(NullFormatter())
        ax.title.set_fontsize(9)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=6, frameon=False)
    fig.text(0.5, 0.005, note, ha="center", va="bottom", fontsize=7)
    fig.tight_layout(rect=(0, 0.03 if note else 0, 1, 1))
    fig.savefig(path)


def accuracy_vs_time(panels, path, note="", ylabel="L1(ρ)"):
    """An L1 error (ylabel) against solve wall time, log-log, one panel per problem, one colour per method, marker =
    backend/precision, the method's Pareto front as a line. panels: [(title, {method: (points, front)})],
    points {(backend, fp): (times, errors)}, front [(time, error), ...]."""
    fig, axes = _panels(max(len(panels), 1))
    axes[0].set_title("no accuracy points in this run")
    for ax, (title, methods) in zip(axes, panels):
        for method, (points, front) in methods.items():
            colour = COLOURS.get(method, "k")
            for key, marker in MARKERS.items():
                if key in points:
                    ax.scatter(*points[key], marker=marker, s=16, facecolors="none", edgecolors=colour,
                               linewidths=0.8)
            ax.plot(*zip(*front), "-", color=colour, lw=1.2, label=method)
        ax.set_title(title)
    _save_log(fig, path, note, xlabel="solve wall time [s]", ylabel=ylabel)


def convergence(panels, path):
    """L1(rho) against N, one panel per problem. panels: [(title, {method: (n, errors, label)})]."""
    fig, axes = _panels(max(len(panels), 1))
    axes[0].set_title("no accuracy points in this run")
    for ax, (title, methods) in zip(axes, panels):
        for method, (n, err, label) in methods.items():
            ax.plot(n, err, "o-", ms=3, color=COLOURS.get(method, "k"), label=label)
        ax.set_title(title)
    _save_log(fig, path, xlabel="N (particles)", ylabel="L1(ρ)")


def step_scaling(curves, path, reference=None):
    """Time per step against N. curves: [(method, fp, n, t, label)]; reference: (n, t) of a slope-1 line."""
    fig, (ax,) = _panels(1)
    for method, fp, n, t, label in curves:
        ax.plot(n, t, "o-" if fp == "f64" else "s--", ms=3, color=COLOURS.get(method, "k"), label=label)
    if reference is not None:
        ax.plot(*reference, "k:", lw=0.8, label="slope 1")
    _save_log(fig, path, xlabel="N (particles)", ylabel="time per step [s]",
              title="2D implosion, whole step (cpu, median)")


def pass_throughput(groups, path):
    """Pairs/s of the force pass per method and of the density pass, against N, with the force target.
    groups: [(fp, {method: (n, force pairs/s)}, (n, density pairs/s), force target)]."""
    fig, (ax,) = _panels(1)
    for fp, force, density, target in groups:
        ls = "-" if fp == "f64" else "--"
        for method, (n, f) in force.items():
            ax.plot(n, f, "o" + ls, ms=3, color=COLOURS.get(method, "k"), label=f"force {method} {fp}")
        ax.plot(*density, "^" + ls, ms=3, color="k", label=f"density {fp}")
        ax.axhline(target, color="grey", ls=ls, lw=0.7)
    _save_log(fig, path, xlabel="N (particles)", ylabel="pair interactions / s (best of k)",
              title="density and force passes, 2D implosion (grey: force targets)")


# ---------------------------------------------------------------------------------------------- stability
def completion_and_drift(cases, rows, extras, path):
    """Left: t_reached / t_end per case (problem, h_mode) and method (1 = completed; failed bars hatched and
    labelled with the failing field). Right: energy drift |E - E0|/E0 after every step, one panel per case.
    rows: dicts with problem, h_mode, method, t_reached, t_end, status, failure ({field} or None); extras:
    dicts with t and drift, the per-step series (same order)."""
    methods = list(dict.fromkeys(r["method"] for r in rows))
    fig = _figure((15, 4.2 + 1.6 * ((len(cases) + 1) // 2)), 110)
    ax = fig.add_subplot(1, 3, 1)
    width = 0.8 / len(methods)
    for k, m in enumerate(methods):
        for c, case in enumerate(cases):
            r = next((r for r in rows if (r["problem"], r["h_mode"]) == case and r["method"] == m), None)
            if r is None:
                continue
            frac, ok, x = max(r["t_reached"] / r["t_end"], 1e-6), r["status"] == "completed", \
                c + (k - (len(methods) - 1) / 2) * width
            ax.bar(x, frac, width, color=METHOD_STYLE[k % 5], hatch=None if ok else "//", edgecolor="k", lw=0.5,
                   label=m if c == 0 else None)
            if not ok:
                ax.text(x, frac * 1.3, f"✗ {(r['failure'] or {}).get('field', r['status'])}", rotation=90,
                        ha="center", va="bottom", fontsize=7)
    ax.set_yscale("log")
    ax.set_ylim(1e-6, 3)
    ax.axhline(1.0, color="k", lw=0.6)
    ax.set_xticks(range(len(cases)))
    ax.set_xticklabels([f"{p}\n({h} h)" for p, h in cases], fontsize=8)
    ax.set_ylabel("t reached / t_end  (1 = completed)")
    ax.set_title("completion or failure time")
    ax.legend(fontsize=7, frameon=False, loc="lower left")
    nrow = (len(cases) + 1) // 2  # the drift panels fill the two right columns, two per row
    for c, case in enumerate(cases):
        axe = fig.add_subplot(nrow, 3, 3 * (c // 2) + 2 + c % 2)
        for k, m in enumerate(methods):
            for r, e in zip(rows, extras):
                if (r["problem"], r["h_mode"]) == case and r["method"] == m and e.get("t") is not None:
                    d = np.maximum(np.asarray(e["drift"]), DRIFT_FLOOR)
                    axe.plot(np.asarray(e["t"]) / r["t_end"], d, LINES[k % 5], color=METHOD_STYLE[k % 5], lw=1,
                             label=m)
                    if r["status"] != "completed":
                        axe.plot(e["t"][-1] / r["t_end"], d[-1], "x", color=METHOD_STYLE[k % 5], ms=8)
        if c == 0:
            axe.legend(fontsize=7, frameon=False)
        axe.set_yscale("log")
        axe.set_xlim(0, 1)
        axe.set_title(f"{case[0]} ({case[1]} h): energy drift", fontsize=9)
        axe.set_xlabel("t / t_end", fontsize=8)
        axe.tick_params(labelsize=7)
    fig.tight_layout()
    fig.savefig(path)


def density_profiles(panels, path):
    """Density against x on log axes, one panel per method. panels: [(title, exact, curves)] with exact
    (x, rho) or None and curves [(x, rho, marker, label)]."""
    fig = _figure((4.2 * len(panels), 4), 110)
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, (title, exact, curves) in zip(axes, panels):
        if exact is not None:
            ax.plot(*exact, "k-", lw=1, label="exact")
        for x, rho, marker, label in curves:
            ax.plot(x, rho, marker, ms=2, mfc="none", label=label)
        ax.set_yscale("log")
        ax.set_xlabel("x")
        ax.set_ylabel("density ρ")
        ax.set_title(title, fontsize=10)
        ax.legend(fontsize=7, frameon=False, loc="upper center")
    fig.tight_layout()
    fig.savefig(path)


def implosion_series(runs, path):
    """Contact pressure jump, energy drift and mirror-symmetry error over time, per method (x: failure).
    runs: [(row, extra)]: row with method, status, t_reached; extra with frames (dicts t, contact_dp,
    contact_dp90, symmetry), t and drift."""
    fig = _figure((15, 4), 110)
    axes = fig.subplots(1, 3)
    for k, (r, e) in enumerate(runs):
        color, f = METHOD_STYLE[k % 5], e["frames"]
        t = np.array([q["t"] for q in f])
        axes[0].plot(t, [q["contact_dp"] for q in f], "-", color=color, label=f"{r['method']} median")
        axes[0].plot(t, [q["contact_dp90"] for q in f], ":", color=color, label=f"{r['method']} 90 %")
        axes[1].plot(e["t"], np.maximum(e["drift"], DRIFT_FLOOR), "-", color=color, label=r["method"])
        axes[2].plot(t, np.maximum([q["symmetry"] for q in f], 1e-17), "-", color=color, label=r["method"])
        if r["status"] != "completed":
            for ax, y in ((axes[1], max(e["drift"][-1], DRIFT_FLOOR)), (axes[2], max(f[-1]["symmetry"], 1e-17))):
                ax.plot(r["t_reached"], y, "x", color=color, ms=9)
    titles = ("contact pressure jump |p_i - p_j| / p̄ (cross-contact pairs)", "energy drift |E - E0| / E0",
              "symmetry error (p, ρ; mirror partner of t = 0)")
    for ax, title in zip(axes, titles):
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("t")
        ax.legend(fontsize=7, frameon=False)
    axes[1].set_yscale("log")
    axes[2].set_yscale("log")
    fig.tight_layout()
    fig.savefig(path)


def pressure_scatter(runs, path):
    """Pressure of every particle at the kept times and at the end, one row per method. runs: [(title prefix,
    failed, states)], states {key: dict(x, p, t)} with key "end" for the end state."""
    ncol = max(len(states) for _, _, states in runs)
    fig = _figure((3.6 * ncol, 3.4 * len(runs)), 110)
    axes = fig.subplots(len(runs), ncol, squeeze=False)
    for (method, failed, states), row in zip(runs, axes):
        for ax, (key, st) in zip(row, states.items()):
            sc = ax.scatter(st["x"][:, 0], st["x"][:, 1], c=st["p"], s=1.5, cmap="viridis", vmin=0.1, vmax=1.6)
            ax.set_aspect("equal")
            ax.set_title(f"{method}: p at t = {st['t']:.3g}" + (" (failed)" if key == "end" and failed else ""),
                         fontsize=9)
            ax.tick_params(labelsize=6)
        fig.colorbar(sc, ax=row[-1], fraction=0.046)
    fig.tight_layout()
    fig.savefig(path)


# ---------------------------------------------------------------------------------------------- resolution
def resolution_chart(rows, conv, path):
    """Implosion at resolution (tisph.studies.implosion_resolution): left, the closest pair / dx over time per
    method (colour) and n (line style, coarse to fine); right, the self-convergence L1(rho) against n per
    method at each checkpoint time (solid t = 0.1, dashed t = 0.6)."""
    fig = _figure((10.5, 4.2), 90)
    ax, bx = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    ns = sorted({r["n"] for r in rows})
    for r in rows:
        if r.get("times"):
            ax.plot(r["times"], r["closest"], LINES[ns.index(r["n"]) % len(LINES)],
                    color=COLOURS.get(r["method"], "grey"), label=f"{r['method']} n = {r['n']}")
    ax.axhline(0.2, color="grey", lw=0.8)
    ax.set(yscale="log", xlabel="t", ylabel="closest pair / dx", title="particle clumping")
    ax.legend(fontsize=6, ncol=2)
    for method, by_t in conv.items():
        for t, e in by_t.items():
            bx.plot(e["n"], e["rho"], "-o" if t == "0.1" else "--s", color=COLOURS.get(method, "grey"),
                    label=f"{method} t = {t} (ref. n = {e['ref']})")
    bx.set(xscale="log", yscale="log", xlabel="n (particles per side)", ylabel="L1(ρ) against the finest run",
           title="self-convergence")
    bx.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path)
