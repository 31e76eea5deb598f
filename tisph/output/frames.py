"""Frames of a 2D run: pressure and density interpolated onto pixels, rendered, appended to one MP4 per field
and method (renders/<scene>/<method>_<field>.mp4), PNG stills at the scene's still times, and the images
and wall profiles kept for the paper's figures.

Pictures never end a run: a video writer that fails (ffmpeg missing, killed, the disk full) stops the
videos, says so once on stderr (`video_problem`), and the simulation, its snapshots and stills go on; a
frame that cannot be drawn stops the frames of that method with one warning. A restart into a directory
that holds the earlier run's MP4s writes its own beside them (`<method>_<field>_from_t<time>.mp4`), so
nothing written is replaced.

The CLI draws frames in a worker process (output/frame_worker.py), which runs this `FrameSink` on the states
the run sends it, so that the time steps go on while it draws; `--frames-in-process` draws them here.
"""
import sys
from pathlib import Path

import numpy as np

from ..errors import ConfigError, TisphError

FIELDS = (("pressure", "p", "p_range"), ("density", "rho", "rho_range"))

_video_off = None   # the reason the videos stopped in this process (one message), or None


def reset_video():
    """Forget an earlier video failure (the CLI calls it at the start of each command)."""
    global _video_off
    _video_off = None


def video_problem():
    return _video_off


def parse_floats(text, name=None):
    """'0.1,1.6' or '(0.1, 1.6)' -> [0.1, 1.6]; text that is not a list of numbers is a ConfigError."""
    try:
        return [float(v) for v in str(text).replace("(", "").replace(")", "").split(",") if v.strip()]
    except ValueError:
        raise ConfigError(f"{name or 'value'}={text!r} is not a list of numbers written a,b") from None


def still_problems(cfg):
    """The still times of cfg.options['stills'] that no frame of this run will reach: (past_end, not_frame)
    lists (a still is drawn at an output time only)."""
    stills = parse_floats(cfg.options.get("stills", ""), "stills")
    times = cfg.output_times()
    past = [s for s in stills if s > cfg.t_end * (1 + 1e-9)]
    off = [s for s in stills if s not in past and not any(abs(s - t) < 1e-9 * max(1.0, s) for t in times)]
    return past, off


def _save_png(path, rgb):
    import imageio.v2 as imageio
    from .writers import atomic_path
    with atomic_path(path) as tmp:
        imageio.imwrite(tmp, rgb)


def mp4_paths(out_dir, method):
    """{field name: MP4 path} of a method's videos (renders/<scene>/<method>_<field>.mp4)."""
    return {name: Path(out_dir) / f"{method}_{name}.mp4" for name, _, _ in FIELDS}


def restart_paths(paths, method, restart_t):
    """The MP4 paths of a run that restarts at restart_t (None: not a restart): where the names already exist,
    new files beside them (<method>_<field>_from_t<time>.mp4), with one note saying so."""
    paths = dict(paths)
    if restart_t is None or not any(p.exists() for p in paths.values()):
        return paths
    tag = f"{restart_t:.6g}"
    for name, path in paths.items():
        cand, k = path.with_name(f"{method}_{name}_from_t{tag}.mp4"), 2
        while cand.exists():
            cand, k = path.with_name(f"{method}_{name}_from_t{tag}-{k}.mp4"), k + 1
        paths[name] = cand
    print(f"tisph: note: {method}: restart at t = {tag}; its MP4s are "
          f"{', '.join(p.name for p in paths.values())}, beside the earlier ones (kept)", file=sys.stderr)
    return paths


def interp_key(cfg, res=None):
    side = res or int(cfg.options.get("res", 320))
    return (tuple(cfg.box_lo), tuple(cfg.box_hi), (side, side), cfg.kernel)


def renderer_key(cfg, renderer_name):
    frame = int(cfg.options.get("frame_px", 640))  # frame width in pixels (the picture, not the field grid)
    return (renderer_name, tuple(cfg.box_lo), tuple(cfg.box_hi), (frame, frame * 7 // 8))


STATE_KEYS = ("t", "x", "m", "rho", "h", "p")   # what a frame reads of the state (what a worker sends)


def make_interp(key, n):
    """An interpolator for `interp_key` sized for n particles (a later, larger n grows it in place)."""
    from ..render.grid import FieldInterpolator
    box_lo, box_hi, res, kernel = key
    return FieldInterpolator(box_lo, box_hi, res, kernel_name=kernel, n_max=n, fields=len(FIELDS))


def shared_interp():
    """A `make_interp` that keeps one interpolator per key for all the methods of a command (its kernels
    compile once; it grows for a larger n): for the frame worker and the side-by-side frame host."""
    shared = {}

    def interp(key, n):
        if key not in shared:
            shared[key] = make_interp(key, n)
        return shared[key]
    return interp


def make_frame_renderer(key):
    from ..render import make_renderer
    name, box_lo, box_hi, res = key
    return make_renderer(name, box_lo=box_lo, box_hi=box_hi, res=res)


class FrameSink:
    """The frames of one method, drawn in this process (output/frame_worker.py runs the same class in a
    worker process). The interpolator is made at the first frame, for its number of particles, by
    `make_interp(interp_key, n)` (the worker passes one that keeps it across methods)."""

    def __init__(self, scene, cfg, out_dir, method, renderer_name, res=None, fps=10, *, make_interp=make_interp):
        self.cfg, self.method, self.out_dir, self.fps = cfg, method, Path(out_dir), fps
        self._interp_key = interp_key(cfg, res)
        self.res = self._interp_key[2]
        self._make_interp, self.interp = make_interp, None
        # one renderer per field: a renderer keeps its axes and colour bar while the levels do (render/mpl.py)
        self.renderers = {name: make_frame_renderer(renderer_key(cfg, renderer_name)) for name, _, _ in FIELDS}
        self.ranges = {key: parse_floats(cfg.options[opt], opt) if opt in cfg.options else None
                       for _, key, opt in FIELDS}
        self.still_times = parse_floats(cfg.options.get("stills", ""), "stills")
        (self.out_dir / "stills").mkdir(parents=True, exist_ok=True)
        self.paths = mp4_paths(self.out_dir, method)
        self.writers = {}  # opened at the first frame
        self.stills = {}   # (method, t) -> {field: image}
        self.frames = 0
        self._drawing = True

    def start(self, method, restart_t=None):
        """Before the first frame: a restart whose MP4 names already exist writes new files beside them."""
        self.paths = restart_paths(self.paths, method, restart_t)

    def _video(self, name, rgb):
        global _video_off
        if _video_off is not None or rgb is None:
            return
        from .video import Mp4Writer
        try:
            if name not in self.writers:
                self.writers[name] = Mp4Writer(self.paths[name], fps=self.fps)
            self.writers[name].append(rgb)
        except TisphError as exc:
            _video_off = str(exc)
            self._close_writers()
            print(f"tisph: warning: {exc}; no more MP4s in this run (what decodes is kept), the simulation "
                  f"and its snapshots go on", file=sys.stderr)

    def frame(self, sim, method, state=None):
        """Draw the frame of `sim` (or of `state`, its `sim.state()` when the caller has it already)."""
        self.draw(state if state is not None else sim.state(), method)

    def draw(self, st, method):
        """Draw the frame of a state dict (t, x, m, rho, h, p as `Simulation.state()` gives them)."""
        if not self._drawing:
            return
        try:
            self._frame(st, method)
        except TisphError:
            raise  # an output that cannot be written (OutputError): the run stops there
        except (KeyboardInterrupt, SystemExit):
            raise
        except Exception as exc:
            self._drawing = False
            why = " ".join(str(exc).split()) or "(no message)"
            print(f"tisph: warning: {method}: a frame at t = {st['t']:.6g} cannot be drawn "
                  f"({type(exc).__name__}: {why}); no more frames for {method}, the run goes on", file=sys.stderr)

    def _frame(self, st, method):
        t = st["t"]
        n = len(st["x"])
        if self.interp is None:
            self.interp = self._make_interp(self._interp_key, n)
        images = {}
        qs = [st[key] for _, key, _ in FIELDS]
        imgs = self.interp.interpolate_fields(st["x"], st["m"], st["rho"], st["h"], qs, normalise=True)  # one gather
        for (name, key, _), img in zip(FIELDS, imgs):
            lim = self.ranges[key] or (float(np.nanmin(img)), float(np.nanmax(img)))
            rgb = self.renderers[name].render(img, title=f"{method}: {name}, t = {t:.3f}", vmin=lim[0], vmax=lim[1],
                                       label=name)
            self._video(name, rgb)
            images[key] = img
            if self._is_still(t) and rgb is not None:
                path = self.out_dir / "stills" / f"{method}_{name}_t{t:.3f}.png"
                try:
                    _save_png(path, rgb)
                except OSError as exc:
                    from ..errors import OutputError
                    raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
        if self._is_still(t):
            self.stills[(method, round(t, 9))] = images
        self.frames += 1

    def _is_still(self, t):
        return any(abs(t - s) < 1e-9 * max(1.0, s) for s in self.still_times)

    def _close_writers(self):
        """Close every writer; failures to finish are one warning (each file keeps what decodes)."""
        global _video_off
        writers, self.writers = self.writers, {}
        failed = []
        for w in writers.values():
            try:
                w.close()
            except TisphError as exc:
                failed.append(exc)
        if failed and _video_off is None:
            _video_off = str(failed[0])
            more = f" (and {len(failed) - 1} more MP4 of this method the same way)" if len(failed) > 1 else ""
            print(f"tisph: warning: {failed[0]}{more}; no more MP4s in this run, the simulation and its "
                  f"snapshots go on", file=sys.stderr)

    def close(self):
        self._close_writers()
