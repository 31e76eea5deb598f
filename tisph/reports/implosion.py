"""Report of the implosion: the paper's figures 5-6 (pressure and density contours of every method side by
side at the still times) and 7-8 (pressure and density along y = 0 of the quarter box, which is y = 0.3
of the full box, at the same times), plus a summary table (diagnostics at the end of each run)."""
from pathlib import Path

import numpy as np

from ..analysis.metrics import relative_change
from ..output.frames import parse_floats
from ..output.writers import write_json


def write_report(scene, cfg, results, out_dir, *, quiet=False):
    from ..render.mpl import panel_figure, profile_figure
    out_dir = Path(out_dir)
    stills = {}
    for r in results:
        stills.update(r.get("stills") or {})
    for number, (key, name, opt) in ((5, ("p", "pressure", "p_range")), (6, ("rho", "density", "rho_range"))):
        images = {k: v[key] for k, v in stills.items()}
        if images:
            lim = parse_floats(cfg.options[opt])
            panel_figure(images, out_dir / f"fig{number}_{name}_contours.png", name, lim[0], lim[1],
                         box_lo=cfg.box_lo, box_hi=cfg.box_hi)
    lo, hi = np.asarray(cfg.box_lo), np.asarray(cfg.box_hi)
    for number, (key, name) in ((7, ("p", "pressure")), (8, ("rho", "density"))):
        curves = {}
        for (method, t), imgs in stills.items():
            img = imgs[key]
            row = img.shape[0] // 2 if cfg.options["geometry"] == "full" else 0  # y = 0.3 (full) or y = 0
            s = lo[0] + (np.arange(img.shape[1]) + 0.5) * (hi[0] - lo[0]) / img.shape[1]
            curves[(method, t)] = (s, img[row])
        if curves:
            where = "y = 0.3" if cfg.options["geometry"] == "full" else "y = 0"
            profile_figure(curves, out_dir / f"fig{number}_{name}_profiles.png", f"{name} along {where}")
    rows = []
    for r in results:
        d0, d1 = r["diagnostics"][0], r["diagnostics"][-1]
        rows.append(dict(method=r["method"], n=r["n"], t=d1["time"], steps=r["steps"], wall_s=r["wall_s"],
                         particle_steps_per_s=r["particle_steps_per_s"],
                         pair_interactions_per_s=r["pairs_per_s"],
                         mass_change=relative_change(d0["mass"], d1["mass"]),
                         energy_drift=r["energy_drift"], symmetry_error=d1.get("symmetry_error"),
                         min_p=min(row["min_p"] for row in r["diagnostics"]),
                         failure=str(r["failure"]) if r["failure"] else "",
                         side_by_side=r.get("side_by_side")))  # dict(workers, threads): a shared wall time
    write_json(out_dir / "summary.json", rows)
    if not quiet:
        for row in rows:
            print(f"{row['method']:16s} t={row['t']:.3f} steps={row['steps']} wall={row['wall_s']:.1f}s "
                  f"energy drift={row['energy_drift']:.2e} symmetry={row['symmetry_error']:.2e} "
                  f"{'FAILED: ' + row['failure'] if row['failure'] else ''}")
    return rows
