"""`--live`: a window that shows the running simulation (pressure and time), through ti.ui (GGUI).

2D scenes show the pressure contours of render/tiui.py's `ContourFrame` (the frames' bands, isolines and
colour bar, at the scene's `p_range`); 1D scenes show p against x, one dot per particle. The window is
updated from the runner's per-step hook every `every` steps, and `every` follows the measured cost: after
each update it is set so that drawing takes about BUDGET of the run time (the limit is 10 %), and the
window is never updated more than MAX_FPS times a second. The first picture (the initial state, which
compiles the interpolation and frame kernels) is drawn before the run starts.

Where no window can be opened (DISPLAY unset, no X server, no Vulkan device for GGUI), `open_live` prints one
line and returns None, and the run goes on headless. GLFW ends the whole process (exit status 1) when it
cannot reach a display, so a window is first tried in a short-lived child process; meanwhile one X
connection is held open (`DisplayHold`), so that a bare Xvfb (xvfb-run) does not reset between the child's
disconnect and the window's connect and refuse the window.
"""
import atexit
import ctypes
import ctypes.util
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from ..errors import BackendError

BUDGET = 0.04          # share of the run time spent drawing, aimed at (limit 10 %: margin for a busy machine)
MAX_FPS = 30.0         # updates per second at most (a screen shows no more)
EMA = 0.3              # weight of the newest sample in the step-time average
PROBE_TIMEOUT_S = 60   # the child that tries a window: Taichi import + GGUI start take ~1 s

_PROBE = """
import os
os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
import taichi as ti
from tisph import backend
backend.init("cpu", "f32")
w = ti.ui.Window("tisph probe", (32, 32), show_window=True, vsync=False)
w.get_canvas().set_background_color((0.0, 0.0, 0.0))
w.show()
w.destroy()
print("tisph-live-probe-ok")
"""


def display_problem():
    """None if a GGUI window can be opened on $DISPLAY, else the reason in a few words."""
    display = os.environ.get("DISPLAY", "")
    if not display:
        return "no display (DISPLAY is not set)"
    with tempfile.TemporaryDirectory(prefix="tisph-live-") as tmp:   # ImGui writes imgui.ini in the cwd
        try:
            res = subprocess.run([sys.executable, "-c", _PROBE], cwd=tmp, capture_output=True, text=True,
                                 timeout=PROBE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            return f"no window could be opened on DISPLAY={display} within {PROBE_TIMEOUT_S} s"
    if res.returncode == 0 and "tisph-live-probe-ok" in res.stdout:
        return None
    lines = [ln.strip() for ln in (res.stderr + res.stdout).splitlines()
             if ln.strip() and not ln.startswith("[Taichi]")]
    why = lines[-1] if lines else f"exit status {res.returncode}"
    return f"no window could be opened on DISPLAY={display} ({why})"


class DisplayHold:
    """One X connection to $DISPLAY held open while the window is tried and shown. An X server resets when
    its last client disconnects (Xvfb and `xvfb-run` do, unless started with -noreset), and a client that
    connects during the reset is refused: the probe child's disconnect could reset a bare Xvfb just as the
    window connected, and GLFW then ended the whole run (seen in CI, 2026-12-23). With this connection open the
    server is never left without a client. Needs libX11 (which GLFW loads anyway); without it, nothing is held."""

    def __init__(self, display):
        self._x = self._dpy = None
        path = ctypes.util.find_library("X11") if display else None
        if path is None:
            return
        try:
            x = ctypes.CDLL(path)
        except OSError:
            return
        x.XOpenDisplay.restype, x.XOpenDisplay.argtypes = ctypes.c_void_p, [ctypes.c_char_p]
        x.XCloseDisplay.argtypes = [ctypes.c_void_p]
        dpy = x.XOpenDisplay(display.encode())
        if dpy:
            self._x, self._dpy = x, dpy

    @property
    def held(self):
        return self._dpy is not None

    def release(self):
        if self._dpy is not None:
            self._x.XCloseDisplay(self._dpy)
            self._dpy = None


def open_live(scene, cfg, *, quiet=False):
    """A LiveView for this run, or None after one line on stderr saying why none can be shown."""
    hold = DisplayHold(os.environ.get("DISPLAY", ""))
    problem = display_problem()
    if problem is None:
        try:
            view = LiveView(scene, cfg, quiet=quiet)
            view.hold = hold   # released when the window closes
            return view
        except BackendError as exc:
            problem = str(exc)
    hold.release()
    print(f"tisph: --live: {problem}; the run goes on headless", file=sys.stderr)
    return None


class LiveView:
    """The live window. `hook(method)` gives the runner's per-step callback; `close()` ends it and prints
    how many updates it drew and what share of the run time they took."""

    def __init__(self, scene, cfg, *, quiet=False):
        from ..physics.eos import IdealGas
        from ..output.frames import parse_floats
        from .tiui import ContourFrame, make_window
        self.cfg, self.dim, self.quiet = cfg, cfg.dim, quiet
        if self.dim not in (1, 2):
            raise BackendError(f"--live shows 1D and 2D scenes, not {self.dim}D")
        st = scene.initial_state(cfg).validated(cfg, IdealGas(cfg.gamma))   # NumPy: the warm-up picture
        st["p"] = IdealGas(cfg.gamma).pressure_np(st["rho"], st["u"])
        p_range = parse_floats(cfg.options["p_range"]) if "p_range" in cfg.options else None
        side = int(cfg.options.get("res", 320))
        if self.dim == 2:
            from .grid import FieldInterpolator
            self.interp = FieldInterpolator(cfg.box_lo, cfg.box_hi, self._image_res(cfg, len(st["m"]), side),
                                            kernel_name=cfg.kernel, n_max=len(st["m"]))
            self.frame = ContourFrame(cfg.box_lo, cfg.box_hi, (side, side))
            self.p_range = p_range
        else:
            import taichi as ti
            self.frame = ContourFrame((0.0, 0.0), (1.6, 1.0), (1.6 * side, side), bar=False)
            hi = float(np.max(st["p"]))
            self.p_range = p_range or (0.0, 1.15 * hi if hi > 0 else 1.0)   # initial max + room for overshoot
            self.dots = ti.Vector.field(2, ti.f32, shape=len(st["m"]))
        self.window = make_window(self.frame.frame_size, show=True)
        self.canvas = self.window.get_canvas()
        self.every = 1            # steps between updates (adapted)
        self.updates = 0
        self.draw_s = 0.0         # time spent drawing during the run
        self.run_s = 0.0          # run time covered by the hook (steps + drawing)
        self._costs = []          # the last few draw costs [s] (their median sets `every`)
        self._step = None         # average time per step without drawing [s]
        self._since = 0
        self._last = None
        self._method = ""
        self._closed = False
        self.hold = None           # open_live's DisplayHold
        t0 = time.perf_counter()
        self._draw(st, 0.0, 0, "initial state")   # compiles the kernels
        t1 = time.perf_counter()
        self._draw(st, 0.0, 0, "initial state")   # the cost of an update, before any is drawn in the run
        self._costs.append(time.perf_counter() - t1)
        self.warmup_s = time.perf_counter() - t0
        atexit.register(self._destroy)   # a run that raises still closes the window (and imgui.ini's cwd)

    @staticmethod
    def _image_res(cfg, n, side):
        """Interpolation pixels per axis: two per particle spacing, at most the window's. The pixel gather
        is most of an update's cost (~80 ms at 320^2 on 2 cores), and the frame samples the image
        bilinearly, so a coarser image still gives smooth bands."""
        ext = np.asarray(cfg.box_hi, float) - np.asarray(cfg.box_lo, float)
        per_length = math.sqrt(n / float(np.prod(ext)))
        return tuple(int(min(side, max(16, math.ceil(2.0 * e * per_length)))) for e in ext)

    # ------------------------------------------------------------ drawing
    def _draw(self, st, t, steps, method):
        title = f"{method}: pressure, t = {t:.4f}, step {steps}"
        if self.dim == 2:
            img = self.interp.interpolate(st["x"], st["m"], st["rho"], st["h"], st["p"], normalise=True)
            lo, hi = self.p_range or (float(np.nanmin(img)), float(np.nanmax(img)))
            frame = self.frame.compose(img, title=title, vmin=lo, vmax=hi, label="pressure")
            self.canvas.set_image(frame)
        else:
            lo, hi = self.p_range
            frame = self.frame.compose(None, title=f"{title}  (p from {lo:.3g} to {hi:.3g})", vmin=lo, vmax=hi)
            self.canvas.set_image(frame)
            ax0, ay0, aw, ah = self.frame.axes
            w, h = self.frame.frame_size
            xl, xh = self.cfg.box_lo[0], self.cfg.box_hi[0]
            px = (ax0 + (st["x"][:, 0] - xl) / (xh - xl) * aw) / w
            py = (ay0 + np.clip((st["p"] - lo) / (hi - lo), 0.0, 1.0) * ah) / h
            self.dots.from_numpy(np.stack([px, py], axis=1).astype(np.float32))
            self.canvas.circles(self.dots, radius=2.0 / h, color=(0.1, 0.2, 0.7))
        self.window.show()

    # ------------------------------------------------------------ the runner's hook
    def hook(self, method):
        """The per-step callback for `method` (runner.run_method's on_step)."""
        self._method = method
        self._last = None
        return self._on_step

    def _on_step(self, sim):
        if self._closed:
            return
        now = time.perf_counter()
        if self._last is not None:
            dt = now - self._last
            self.run_s += dt
            self._step = dt if self._step is None else (1 - EMA) * self._step + EMA * dt
        self._last = now
        self._since += 1
        if self._step is None:
            return
        # steps per update so that drawing takes BUDGET of the time; the median of the last costs ignores
        # a one-off (a first to_numpy compiling, a busy moment)
        cost = float(np.median(self._costs))
        self.every = max(1, math.ceil(cost / (BUDGET * self._step)), math.ceil(1.0 / (MAX_FPS * self._step)))
        if self._since < self.every:
            return
        self._draw(sim.state(order="memory"), sim.t, sim.steps, self._method)
        cost = time.perf_counter() - now
        self.draw_s += cost
        self.run_s += cost
        self.updates += 1
        self._since = 0
        self._costs = (self._costs + [cost])[-5:]
        self._last = time.perf_counter()   # the next step's time starts after the drawing
        if not self.window.running:        # closed by the user
            self._destroy()
            print("tisph: --live: window closed; the run goes on headless", file=sys.stderr)

    # ------------------------------------------------------------ end
    def _destroy(self):
        if not self._closed:
            from .tiui import destroy_window
            self._closed = True
            destroy_window(self.window)
            if self.hold is not None:
                self.hold.release()

    def close(self):
        """Close the window and print the updates drawn and their share of the run time."""
        was_open = not self._closed
        self._destroy()
        if was_open and not self.quiet:
            share = self.draw_s / self.run_s if self.run_s > 0 else 0.0
            w, h = self.frame.frame_size
            updates = f"{self.updates} update{'' if self.updates == 1 else 's'}"
            print(f"tisph: --live: window {w}x{h}, {updates} (every {self.every} steps at the end), "
                  f"{100 * share:.1f} % of {self.run_s:.2f} s run time; first picture and compilation "
                  f"{self.warmup_s:.2f} s before the run", file=sys.stderr)
        return dict(updates=self.updates, every=self.every, draw_s=self.draw_s, run_s=self.run_s)
