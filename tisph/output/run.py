"""Run one scene with one or more methods: the time loop with its plug-ins (diagnostics, snapshots, frames).

A method that fails (physics.md §10) stops with a report of step, time, particle and field; everything written
before stays on disk (CSV rows are flushed per output, snapshots are whole files written atomically, MP4s
are closed), and the other methods still run. A diagnostic that cannot be evaluated is recorded as missing
and never ends a run; a video writer that fails stops its video only (output/frames.py).

A restart (`restart=` a snapshot loaded by `prepare_restart`) is checked against this run (scene, box, n,
dim, method, particles, physics) before any Taichi work. Into the directory of the original run it
continues diagnostics.csv (the rows before the restart step are kept), keeps the earlier meta.json under
`previous_runs`, and writes its MP4s beside the earlier ones (output/frames.py).
"""
import json
import sys
import time
from pathlib import Path

import numpy as np

from .. import backend
from ..analysis.metrics import relative_change
from ..errors import SimulationFailure, StepLimitReached, TisphError
from .writers import (Diagnostics, check_snapshot, git_revision, load_snapshot, package_versions, run_identity,
                      save_snapshot, write_json)


def progress_bar(total, desc, enabled, position=0):
    """A run's progress bar in simulated time on a terminal (line `position`: one per method side by side),
    None elsewhere."""
    if not enabled or not sys.stderr.isatty():
        return None  # logs (CI, files) get the one-line summary per method instead
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit="s(sim)", file=sys.stderr, leave=False, mininterval=0.5,
                position=position,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| t={n:.4g}/{total:.4g} [{elapsed}<{remaining}{postfix}]")


def prepare_restart(path, scene, cfg, method, initial=None):
    """Load the snapshot at `path` and check it belongs to this run of `method` (NumPy only: call it before
    starting Taichi). Returns the snapshot dict; a ConfigError names what differs."""
    snap = path if isinstance(path, dict) else load_snapshot(path)
    if snap.get("_checked") == method:
        return snap
    initial = initial if initial is not None else scene.initial(cfg)
    for note in check_snapshot(snap, run_identity(scene, cfg, method, len(np.asarray(initial.m)))):
        print(f"tisph: note: {note}", file=sys.stderr)
    snap["_checked"] = method
    return snap


class _SnapshotNames:
    """Snapshot paths of a run. In a restart into the directory of an earlier run, a snapshot file that
    exists and holds another time (the earlier run had other output times) is kept, and this run's goes
    beside it as <name>_from_t<restart time>.npz (one note says so); the same time is the continuation of
    the same run and is replaced."""

    def __init__(self, mdir, restart_t):
        self.mdir, self.restart_t, self.noted = Path(mdir), restart_t, False

    def __call__(self, name, t):
        path = self.mdir / name
        if self.restart_t is None or not path.exists():
            return path
        try:
            with np.load(path, allow_pickle=False) as z:
                if float(z["t"]) == float(t):
                    return path
        except Exception:  # not a snapshot we can read: keep it too
            pass
        tag = f"{self.restart_t:.6g}"
        beside, k = path.with_name(f"{path.stem}_from_t{tag}.npz"), 2
        while beside.exists():
            beside, k = path.with_name(f"{path.stem}_from_t{tag}-{k}.npz"), k + 1
        if not self.noted:
            self.noted = True
            print(f"tisph: note: restart at t = {tag}: snapshots of the earlier run at other times are kept; "
                  f"this run's go beside them ({beside.name}, ...)", file=sys.stderr)
        return beside


def _previous_meta(path):
    try:
        old = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return []
    if not isinstance(old, dict):
        return []
    prev = old.pop("previous_runs", [])
    return (prev if isinstance(prev, list) else []) + [old]


def run_method(scene, cfg, method, out_dir, *, frame_sink=None, restart=None, progress=True, on_step=None,
               side_by_side=None):
    """Run `method` on `scene` to cfg.t_end, writing under out_dir/method. Returns a result dict with the
    final state, timings, the diagnostics rows and `failure` (None or the SimulationFailure). `restart`: a
    snapshot path or a dict from `prepare_restart`. `on_step`: an optional callable(sim) called after every
    step (the --live window). `side_by_side`: dict(workers, threads) when the run shares the machine with the
    command's other methods (output/side_by_side.py), recorded in meta.json and the result: its wall time is
    then a share of the machine."""
    from ..core.simulation import Simulation
    mdir = Path(out_dir) / method
    mdir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    initial = scene.initial(cfg)
    snap = prepare_restart(restart, scene, cfg, method, initial) if restart is not None else None
    sim = Simulation(cfg, initial, method=method)
    identity = run_identity(scene, cfg, method, sim.n)
    if snap is not None:
        sim.restore(snap)
    t_setup = time.perf_counter() - t0
    label = f"{scene.name}/{method}"
    diag = Diagnostics(mdir / "diagnostics.csv", cfg.dim, scene.hook("symmetry_error"), label=label,
                       resume_step=sim.steps if snap is not None else None)
    st0 = sim.state()
    first = diag.record(sim, st0)
    restart_path = snap.get("_path") if snap is not None else None
    meta = dict(scene=scene.name, method=method, config=cfg.to_dict(), backend=backend.current(),
                versions=package_versions(), git=git_revision(), restart=restart_path,
                n_particles=sim.n, side_by_side=side_by_side)
    if snap is not None and (mdir / "meta.json").is_file():
        meta["previous_runs"] = _previous_meta(mdir / "meta.json")
    write_json(mdir / "meta.json", meta)
    pairs = [sim.count_pairs()]
    if frame_sink is not None:
        frame_sink.start(method, restart_t=sim.t if snap is not None else None)
        if snap is None:
            frame_sink.frame(sim, method, st0)
    bar = progress_bar(cfg.t_end, method, progress)
    last = [time.perf_counter(), sim.steps]

    def step_hook(s):
        if on_step is not None:
            on_step(s)
        if bar is None:
            return
        bar.update(s.t - bar.n)
        now = time.perf_counter()
        if now - last[0] > 0.5:
            bar.set_postfix_str(f"dt={s.dt:.2e} steps/s={(s.steps - last[1]) / (now - last[0]):.0f}")
            last[0], last[1] = now, s.steps

    target = _SnapshotNames(mdir, sim.t if snap is not None else None)

    def _outputs(s, name):  # one copy of the state per output time, shared by its three writers
        st = s.state()
        diag.record(s, st)
        save_snapshot(target(name, s.t), s, identity, st)
        if frame_sink is not None:
            frame_sink.frame(s, method, st)
    failure, stopped, interrupted = None, None, False
    t_run0 = time.perf_counter()
    steps0 = sim.steps
    try:
        for k, t_out in enumerate(cfg.output_times()):
            if t_out <= sim.t:
                continue
            sim.run(t_out, on_step=step_hook)
            _outputs(sim, f"snapshot_{k:04d}.npz")
            pairs.append(sim.count_pairs())
    except StepLimitReached as exc:  # a requested early stop: outputs as at an output time
        stopped = str(exc)
        _outputs(sim, "snapshot_stop.npz")
    except SimulationFailure as exc:
        failure = exc
        try:
            save_snapshot(target("snapshot_failed.npz", sim.t), sim, identity)
        except TisphError:
            pass
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        if bar is not None:
            bar.close()
        if interrupted:  # the record of what ran, then the interrupt goes on to the CLI (exit 130)
            meta.update(steps=sim.steps, t_final=sim.t, interrupted=True)
            try:
                write_json(mdir / "meta.json", meta)
            except TisphError:
                pass
    wall = time.perf_counter() - t_run0
    steps = sim.steps - steps0
    mean_pairs = float(np.mean(pairs))
    res = dict(method=method, sim=sim, state=sim.state(), steps=steps, wall_s=wall, setup_s=t_setup,
               n=sim.n, pairs_mean=mean_pairs, failure=failure, stopped=stopped, diagnostics=diag.rows,
               pairs_per_s=2.0 * mean_pairs * steps / wall if wall > 0 else float("nan"),
               particle_steps_per_s=sim.n * steps / wall if wall > 0 else float("nan"),
               energy_drift=relative_change(first["energy"], diag.rows[-1]["energy"]), side_by_side=side_by_side)
    meta.update(steps=sim.steps, t_final=sim.t, wall_s=wall, setup_s=t_setup,
                failure=str(failure) if failure else None, stopped=stopped)
    write_json(mdir / "meta.json", meta)
    return res
