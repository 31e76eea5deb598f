"""What a run writes besides pictures: meta.json, diagnostics.csv and .npz snapshots (plug-ins of the loop).

Every file is written atomically: under a temporary name in the same directory (".<name>.<pid>.partial<ext>"),
then renamed over its final name (`atomic_path`), so a run that fails, is interrupted or fills the disk never
leaves a truncated file under a final name. diagnostics.csv grows by whole appended rows (flushed per
output); rewriting it (a restart that continues it) is atomic. A metric that cannot be evaluated is recorded
as missing (an empty CSV cell, null in JSON) with a one-line warning, and the run goes on.
"""
import contextlib
import csv
import json
import math
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np

from ..errors import ConfigError, OutputError

SNAPSHOT_KEYS = ("x", "v", "m", "u", "h", "a", "du", "w", "ident", "t", "step", "dt", "h_max", "method")


def package_versions():
    import importlib.metadata as md
    out = {"python": platform.python_version()}
    for name in ("tisph", "taichi", "numpy", "matplotlib", "imageio", "imageio-ffmpeg"):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            out[name] = None
    return out


def git_revision():
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5)
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=here, capture_output=True, text=True,
                               timeout=5)
        return rev.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "") if rev.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def partial_name(path, pid=None):
    """The temporary name of `path` while process `pid` (default: this one) writes it: hidden, in the same
    directory (so the rename is atomic), with the same extension (tools that infer the format still work)."""
    path = Path(path)
    return path.with_name(f".{path.stem}.{os.getpid() if pid is None else pid}.partial{path.suffix}")


def is_special(path):
    """True if `path` exists and is not a plain file (a link, a device, a FIFO): written in place, since
    replacing it would replace the link or device itself."""
    path = Path(path)
    return path.is_symlink() or (path.exists() and not path.is_file())


@contextlib.contextmanager
def atomic_path(path):
    """Yield the temporary path to write; on success it is renamed over `path`, on any exception removed.
    A `path` that is a link or device (`is_special`) is yielded itself."""
    path = Path(path)
    if is_special(path):
        yield path
        return
    tmp = partial_name(path)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _cannot(path, exc, what="write"):
    return OutputError(f"cannot {what} {path}: {getattr(exc, 'strerror', None) or exc}")


def write_json(path, data):
    """Write JSON atomically; NaN and inf become null (JSON has no NaN), with a clear error if the disk is
    full."""
    path = Path(path)
    try:
        with atomic_path(path) as tmp, open(tmp, "w") as f:
            json.dump(_finite(data), f, indent=2, default=_jsonable, allow_nan=False)
    except OSError as exc:
        raise _cannot(path, exc) from None


def _finite(obj):
    """A copy of obj where non-finite floats (the mark of a missing value) are None."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _finite(obj.tolist())
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def _jsonable(obj):
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)


def warn(msg):
    print(f"tisph: warning: {msg}", file=sys.stderr)


def _cell(v):
    """CSV text of a value: missing (None, NaN) is an empty cell."""
    if v is None or (isinstance(v, (float, np.floating)) and not math.isfinite(v)):
        return ""
    return repr(float(v)) if isinstance(v, (float, np.floating)) else v


class Diagnostics:
    """diagnostics.csv: time, step, dt, mass, momentum components, total energy, min p, wall crossings,
    gradient fallbacks, the closest pair of real particles (a distance: particle clumping shows here), and the
    scene's symmetry error.

    `metrics` maps extra column names to callables(state) -> float (the scene's symmetry_error). A metric
    that raises, or returns something that is not a finite number, is recorded as missing, and one warning
    per metric says why. `resume_step`: a restart that continues this file; the rows before that step are
    kept (the file is rewritten atomically with them), the rest is the continuation's."""

    def __init__(self, path, dim, symmetry=None, *, label="", resume_step=None):
        self.path, self.dim, self.label = Path(path), dim, label
        self.metrics = {"symmetry_error": symmetry} if symmetry is not None else {}
        self.rows = []
        self._warned = set()
        cols = ["time", "step", "dt", "mass"] + [f"momentum_{a}" for a in "xyz"[:dim]] + ["energy", "min_p",
                                                                                         "wall_crossings",
                                                                                         "gradient_fallbacks",
                                                                                         "closest_pair"]
        cols += list(self.metrics)
        self.cols = cols
        kept = self._kept_rows(resume_step) if resume_step is not None else []
        self.kept = len(kept)
        try:
            with atomic_path(self.path) as tmp, open(tmp, "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(cols)
                w.writerows(kept)
        except OSError as exc:
            raise _cannot(self.path, exc) from None

    def _kept_rows(self, step):
        """The rows of the existing file before `step` (a restart that continues it). A file of another
        layout is kept beside, under diagnostics.before_restart.csv, and not continued."""
        if not self.path.is_file():
            return []
        try:
            with open(self.path, newline="") as f:
                rows = list(csv.reader(f))
        except (OSError, UnicodeDecodeError, csv.Error) as exc:
            rows, why = None, str(exc)
        else:
            why = "its columns differ"
        if rows and rows[0] == self.cols:
            k = self.cols.index("step")
            kept = []
            for r in rows[1:]:
                try:
                    if len(r) == len(self.cols) and int(float(r[k])) < step:
                        kept.append(r)
                except ValueError:
                    pass
            return kept
        backup = self.path.with_name("diagnostics.before_restart.csv")
        with contextlib.suppress(OSError):
            os.replace(self.path, backup)
        warn(f"{self.path} is not continued ({why}); the earlier file is kept as {backup.name}")
        return []

    def _metric(self, name, fn, st):
        try:
            val = fn(st)
            val = float(val)
            if not math.isfinite(val):
                raise ValueError(f"it returned {val}")
            return val
        except (KeyboardInterrupt, SystemExit):
            raise
        except Exception as exc:
            if name not in self._warned:
                self._warned.add(name)
                who = f"{self.label}: " if self.label else ""
                why = " ".join(str(exc).split()) or type(exc).__name__
                warn(f"{who}{name} cannot be evaluated at t = {st['t']:.6g} ({type(exc).__name__}: {why}); "
                     f"recorded as missing, the run goes on")
            return float("nan")

    def record(self, sim, state=None):
        """Append the row of `sim` now (`state`: its `sim.state()` when the caller has it already)."""
        tot = sim.totals()
        st = state if state is not None else sim.state()
        row = [sim.t, sim.steps, sim.dt, tot["mass"], *tot["momentum"].tolist(), tot["energy"],
               float(st["p"].min()), sim.wall_crossings, sim.gradient_fallbacks, sim.closest_pair()]
        row += [self._metric(name, fn, st) for name, fn in self.metrics.items()]
        self.rows.append(dict(zip(self.cols, row)))
        try:
            with open(self.path, "a", newline="") as f:
                csv.writer(f).writerow([_cell(v) for v in row])
        except OSError as exc:
            raise _cannot(self.path, exc) from None
        return self.rows[-1]


def run_identity(scene, cfg, method, n_particles):
    """What a snapshot must match to be restarted in a run: the scene, the box, n, dim, method, particle
    count, and the physical settings (kept in the snapshot as `id_*`)."""
    return dict(scene=scene.name, dim=int(cfg.dim), n=int(cfg.n), box_lo=[float(v) for v in cfg.box_lo],
                box_hi=[float(v) for v in cfg.box_hi], method=method, n_particles=int(n_particles),
                physics=json.dumps(_physics(cfg, method), sort_keys=True))


# settings a restart may change: when to stop and write, and how pictures look (not the physics)
RESTART_FREE = {"t_end", "frames", "max_steps", "method", "methods", "cfl", "seed", "options"}
RESTART_FREE_OPTIONS = {"stills", "p_range", "rho_range", "res", "frame_px"}


def _physics(cfg, method):
    from ..physics.methods import METHODS
    d = {k: v for k, v in cfg.to_dict().items() if k not in RESTART_FREE}
    if not getattr(METHODS.get(method), "needs_gradients", False):
        d.pop("gradients", None)  # when gradients are computed: a setting of second-order methods only
    d["options"] = {k: v for k, v in cfg.options.items() if k not in RESTART_FREE_OPTIONS}
    return _finite(d)


def save_snapshot(path, sim, identity=None, state=None):
    """An .npz with the restart data (memory order), the run identity (`id_*`, see `run_identity`) and
    scene-ordered x, v, rho, p, u for analysis (`state`: `sim.state()` when the caller has it). Written
    atomically."""
    snap = sim.snapshot()
    st = state if state is not None else sim.state()
    data = {k: np.asarray(v) for k, v in snap.items()}
    data.update({f"out_{k}": st[k] for k in ("x", "v", "rho", "p", "u", "h", "m")})
    for k, v in (identity or {}).items():
        data[f"id_{k}"] = np.asarray(v)
    path = Path(path)
    try:
        with atomic_path(path) as tmp, open(tmp, "wb") as f:
            np.savez(f, **data)
    except OSError as exc:
        raise _cannot(f"snapshot {path}", exc) from None


def load_snapshot(path):
    """The arrays of a snapshot written by `save_snapshot`; anything else (a missing, empty or foreign
    file, a snapshot without the restart fields) is a ConfigError saying so in one line."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"restart file {str(path)!r} not found")
    if not path.is_file():
        raise ConfigError(f"restart file {str(path)!r} is not a file")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except Exception as exc:  # empty, truncated, random bytes, pickles: np.load raises many kinds
        size = path.stat().st_size if path.exists() else 0
        why = "the file is empty" if size == 0 else f"{type(exc).__name__}: {' '.join(str(exc).split())[:120]}"
        raise ConfigError(f"restart file {path} is not a tisph snapshot (.npz): {why}") from None
    if not isinstance(data, dict):  # np.load of a .npy file gives one array
        raise ConfigError(f"restart file {path} is not a tisph snapshot (.npz): it holds one array")
    missing = [k for k in SNAPSHOT_KEYS if k not in data]
    if missing == ["w"]:  # the one field added since (the energy-exact kicks, physics.md §9a)
        raise ConfigError(f"restart file {path} was written by an older tisph: it lacks w (a.v of the energy-exact "
                          f"kicks, docs/physics.md §9a), so it cannot continue bit for bit; run again from t = 0")
    if missing:
        raise ConfigError(f"restart file {path} is not a tisph snapshot: it lacks {', '.join(missing)}")
    data["_path"] = str(path)
    return data


def check_snapshot(snap, identity):
    """A ConfigError naming every difference between the snapshot and this run (`run_identity`), or
    between the arrays' shapes and the run; returns a list of notes (e.g. an older snapshot that has no
    identity to compare)."""
    path = snap.get("_path", "the snapshot")
    diffs, notes = [], []
    n, dim = identity["n_particles"], identity["dim"]
    if "id_scene" in snap:
        theirs = {k[3:]: snap[k] for k in snap if k.startswith("id_")}
        for key, label in (("scene", "scene"), ("dim", "dim"), ("n", "n"), ("box_lo", "box_lo"),
                           ("box_hi", "box_hi"), ("method", "method"), ("n_particles", "particles")):
            a, b = _plain(theirs.get(key)), _plain(identity[key])
            if a != b:
                diffs.append(f"{label} {_show(a)} (this run: {_show(b)})")
        if not diffs and "physics" in theirs:
            a, b = json.loads(str(theirs["physics"])), json.loads(identity["physics"])
            if "gradients" in b and "gradients" not in a:  # an older tisph: its gradients had their own pass
                a["gradients"] = "pass"
            for key in sorted(set(a) | set(b)):
                if key == "options":
                    for o in sorted(set(a.get(key, {})) | set(b.get(key, {}))):
                        if a.get(key, {}).get(o) != b.get(key, {}).get(o):
                            diffs.append(f"{o} {_show(a.get(key, {}).get(o))} "
                                         f"(this run: {_show(b.get(key, {}).get(o))})")
                elif a.get(key) != b.get(key):
                    diffs.append(f"{key} {_show(a.get(key))} (this run: {_show(b.get(key))})")
    else:
        notes.append(f"restart file {path} has no run identity (an older tisph): only its method and "
                     f"particle count are checked")
        if str(snap["method"]) != identity["method"]:
            diffs.append(f"method {snap['method']} (this run: {identity['method']})")
    shape = np.shape(snap["x"])
    if not diffs and shape != (n, dim):
        diffs.append(f"positions of shape {shape} (this run: {n} particles in {dim}D)")
    if diffs:
        raise ConfigError(f"restart file {path} does not belong to this run: {'; '.join(diffs)}")
    for key in ("x", "v", "u", "h", "m"):
        if np.shape(snap[key])[:1] != (n,) or not np.all(np.isfinite(snap[key])):
            raise ConfigError(f"restart file {path} holds a non-finite or malformed {key} (a failed run's "
                              f"state cannot be continued)")
    return notes


def _plain(v):
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, (list, tuple)):
        return [float(x) for x in v]
    if isinstance(v, (np.integer, int)) and not isinstance(v, bool):
        return int(v)
    return v if v is None else str(v) if not isinstance(v, (int, float)) else v


def _show(v):
    if isinstance(v, list):
        return "(" + ", ".join(f"{x:g}" for x in v) + ")"
    if isinstance(v, str):
        return repr(v)
    return str(v)
