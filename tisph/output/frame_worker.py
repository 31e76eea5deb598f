"""Frames off the time step's critical path: a worker process interpolates, renders and encodes them.

The run sends each output's state (t, x, m, rho, h, p: a few hundred kB at the main job's N) through a
bounded queue (`AHEAD` frames; when it is full the simulation waits, so memory stays flat) and steps on
while the worker draws. The worker runs the same `frames.FrameSink` as an in-process run, on its own Taichi
runtime (`backend.init("cpu", <the run's fp>)`, the one ti.init of that process, with the run's fast-math
setting), so its frames are the in-process ones (tests/test_frames_worker.py compares them). It keeps one
interpolator for all methods of a command (its kernels compile once), and it may lag
into the next method: the CLI waits for it (`finish`) only before the report, which needs the stills.

Failures follow output/frames.py: a frame that cannot be drawn or a video writer that fails is the same one
warning (the worker's stderr is relayed to this process and printed here, so it stays in order with the rest);
an output that cannot be written (OutputError) stops the run at the next output time. A worker that dies stops
the frames and MP4s with one warning and the run goes on; the MP4s it was writing keep what decodes. A worker
that cannot start at all (one warning) leaves the frames to this process, as without it. Every MP4 is closed on
a normal end, a failure and Ctrl-C: the worker ignores SIGINT (a terminal's Ctrl-C reaches the whole process
group), finishes the frames already queued, closes its files and exits when this process says stop, dies or
ends; on SIGTERM it closes them too.
"""
import atexit
import contextlib
import os
import queue
import signal
import sys
import threading
import time

from ..errors import TisphError
from .frames import STATE_KEYS, mp4_paths, restart_paths

AHEAD = 2            # frames queued ahead of the worker at most; then the simulation waits (memory stays flat)
STOP_WAIT_S = 120    # how long the end of a command waits for the worker to finish its frames and close its MP4s
TICK_S = 0.25        # polling period while waiting for the worker (checks that it is alive)
NICE = 10            # the worker's (and its ffmpeg's) scheduling niceness above the run's


class FrameWorker:
    """The worker process of one command, seen from the run. `sink(...)` gives one method's frame sink."""

    def __init__(self, ahead=AHEAD):
        import multiprocessing as mp
        ctx = mp.get_context("spawn")  # never fork a process that runs Taichi (its threads, its LLVM state)
        self._cmd, self._res, self._abort = ctx.Queue(maxsize=ahead), ctx.Queue(), ctx.Event()
        self.dead = None          # why the worker stopped early, or None
        self.ready = False        # the worker has opened a sink (it started)
        self.fallback = False     # it died before that: the sinks draw in this process instead
        self._opened, self._closed, self._sinks = {}, {}, {}
        self._error = None        # a TisphError of the worker, raised here at the next call
        self._stopped = False
        main = threading.current_thread() is threading.main_thread()
        old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None   # the child inherits SIG_IGN
        try:
            self.process = ctx.Process(target=_serve, args=(self._cmd, self._res, self._abort, os.getpid()),
                                       name="tisph-frames", daemon=False)
            self.process.start()
        finally:
            if main:
                signal.signal(signal.SIGINT, old)
        atexit.register(self.shutdown)  # runs before multiprocessing's own exit handler joins the worker

    # ------------------------------------------------------------------ what the run calls
    def configure(self, fp, fast_math):
        """Start the worker's Taichi runtime (after this process's backend.init: the same fp and fast-math)."""
        self._put(("init", None, fp, bool(fast_math)))

    def sink(self, cfg, out_dir, method, renderer_name):
        key = len(self._sinks)
        sink = RemoteSink(self, key, cfg, out_dir, method, renderer_name)
        self._sinks[key] = sink
        self._put(("open", key, cfg, str(out_dir), method, renderer_name))
        return sink

    def finish(self):
        """Wait until the worker has closed every method's MP4s; give each sink its stills. Raises the
        worker's pending TisphError (an output it could not write)."""
        for sink in self._sinks.values():
            sink.close()
        self._wait(lambda: all(k in self._closed for k in self._sinks))
        for key, sink in self._sinks.items():
            if sink.local is None:
                sink.stills, sink.frames = self._closed.get(key, ({}, sink.frames))
        self.raise_pending()

    def shutdown(self):
        """Tell the worker to stop after the frames already queued, and wait until it has (idempotent).
        A second Ctrl-C while waiting drops the frames not yet drawn; the MP4s are closed either way."""
        if self._stopped:
            return
        self._stopped = True
        try:
            try:
                if self.dead is None:
                    self._put(("stop", None), patience=STOP_WAIT_S)
                    self._wait(lambda: not self.process.is_alive(), STOP_WAIT_S)
            except KeyboardInterrupt:
                self._abort.set()
                self.process.join(STOP_WAIT_S / 4)
                raise
        finally:
            if self.process.is_alive():   # stuck: SIGTERM makes it close its files
                self.process.terminate()
                self.process.join(10)
            if self.process.is_alive():
                self.process.kill()
                self.process.join(5)
            with contextlib.suppress(Exception):
                self._poll()
            if self.dead is None and self.process.exitcode not in (0, None):
                self._die(f"it exited with status {self.process.exitcode}")
            self._cmd.cancel_join_thread()

    def raise_pending(self):
        err, self._error = self._error, None
        if err is not None:
            raise err

    # ------------------------------------------------------------------ plumbing
    def _put(self, msg, patience=None):
        """Queue a message; wait while the queue is full (the worker lags). False if the worker is gone."""
        t0 = time.monotonic()
        while self.dead is None:
            try:
                self._cmd.put(msg, timeout=TICK_S)
                return True
            except queue.Full:
                self._poll()
                self._check_alive()
            if patience is not None and time.monotonic() - t0 > patience:
                return False
        return False

    def _poll(self):
        while True:
            try:
                msg = self._res.get_nowait()
            except queue.Empty:
                return
            self._handle(msg)

    def _wait(self, done, timeout=None):
        t0 = time.monotonic()
        while not done() and self.dead is None:
            try:
                self._handle(self._res.get(timeout=TICK_S))
            except queue.Empty:
                self._check_alive()
            if timeout is not None and time.monotonic() - t0 > timeout:
                return False
        return done()

    def _handle(self, msg):
        kind, key = msg[0], msg[1]
        if kind == "text":
            sys.stderr.write(key)
            sys.stderr.flush()
        elif kind == "opened":
            self._opened[key] = msg[2]
            self.ready = True
        elif kind == "error":
            self._error = self._error or msg[2]
        elif kind == "closed":
            self._closed[key] = (msg[2], msg[3])
        elif kind == "failed":
            self._die(key)

    def _check_alive(self):
        if self.dead is None and not self.process.is_alive():
            self._poll()
            if self.dead is None:
                code = self.process.exitcode
                if code == 0 and self._stopped:
                    return
                self._die(f"it exited with status {code}")

    def _die(self, reason):
        self.dead = reason
        self._cmd.cancel_join_thread()
        if not self.ready:  # it never started (e.g. spawn or import failed): nothing was drawn or sent yet
            self.fallback = True
            print(f"tisph: warning: the frame worker could not start ({reason}); the frames are drawn in this "
                  f"process instead", file=sys.stderr)
            return
        from .video import salvage
        for key, sink in self._sinks.items():
            if key not in self._closed:
                for path in sink.paths.values():
                    salvage(path, pid=self.process.pid)
        print(f"tisph: warning: the frame worker stopped ({reason}); no more frames or MP4s in this run (what "
              f"decodes is kept), the simulation and its snapshots go on", file=sys.stderr)


class RemoteSink:
    """One method's frames, drawn by the worker: the interface of `frames.FrameSink` (start, frame, close,
    stills, frames). `stills` is filled by `FrameWorker.finish`. If the worker could not start, `local` (a
    FrameSink in this process) draws them."""

    def __init__(self, worker, key, cfg, out_dir, method, renderer_name):
        self.worker, self.key, self.method = worker, key, method
        self._args = (cfg, out_dir, renderer_name)
        self.paths = mp4_paths(out_dir, method)
        self.stills, self.frames = {}, 0
        self.local = None
        self._first, self._closed = True, False

    def _local(self):
        if self.local is None:
            from .frames import FrameSink
            cfg, out_dir, renderer_name = self._args
            self.local = FrameSink(None, cfg, out_dir, self.method, renderer_name)
            self.local.paths = dict(self.paths)
        return self.local

    def start(self, method, restart_t=None):
        self.paths = restart_paths(self.paths, method, restart_t)
        self.worker._put(("paths", self.key, self.paths))

    def frame(self, sim, method, state=None):
        w = self.worker
        w._poll()
        w._check_alive()
        w.raise_pending()
        if self._closed:
            return
        if self._first and w.dead is None:  # the worker's FrameSink(...) raised? then here, before the first step
            self._first = False
            w._wait(lambda: self.key in w._opened)
            err = w._opened.get(self.key)
            if err is not None:
                raise err
        if w.dead is not None:
            if w.fallback:
                self._local().frame(sim, method, state)
            return
        st = state if state is not None else sim.state()
        if w._put(("frame", self.key, {k: st[k] for k in STATE_KEYS})):
            self.frames += 1

    def close(self):
        if self._closed:
            return
        self._closed = True
        if self.local is not None:
            self.local.close()
            self.stills, self.frames = self.local.stills, self.local.frames
            return
        self.worker._put(("close", self.key))
        self.worker._poll()


# ---------------------------------------------------------------------- the worker process
class _Relay:
    """The worker's sys.stderr: whole lines go to the run, which prints them."""

    def __init__(self, res):
        self.res, self.buf = res, ""

    def write(self, text):
        self.buf += text
        if "\n" in self.buf:
            done, self.buf = self.buf.rsplit("\n", 1)
            self.res.put(("text", done + "\n"))
        return len(text)

    def flush(self):
        if self.buf:
            self.res.put(("text", self.buf))
            self.buf = ""

    def isatty(self):
        return False


def _portable(exc):
    """The exception to send back: a TisphError as it is (its message is the one-line report), else one."""
    if isinstance(exc, TisphError):
        import pickle
        try:
            return pickle.loads(pickle.dumps(exc))
        except Exception:
            return TisphError(str(exc))
    return TisphError(f"{type(exc).__name__}: {' '.join(str(exc).split()) or '(no message)'}")


def _terminate(signum, frame):
    raise SystemExit(128 + signum)


def _next(cmd, parent):
    """The next message, or None when the run's process is gone."""
    while True:
        try:
            return cmd.get(timeout=1.0)
        except queue.Empty:
            if os.getppid() != parent:
                return None


def _serve(cmd, res, abort, parent):
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _terminate)
    with contextlib.suppress(OSError):
        os.dup2(2, 1)  # stdout carries only the run's results: whatever the worker prints goes to stderr
    with contextlib.suppress(OSError, AttributeError):
        os.nice(NICE)  # the time steps first: the worker draws on what the run leaves of the cores
    sinks = {}
    try:
        from .. import backend
        backend.import_taichi(quiet=True)  # before sys.stderr is replaced (Taichi inspects the streams)
        from . import frames
        sys.stderr = _Relay(res)

        interp = frames.shared_interp()  # one interpolator per key for the whole command
        while True:
            msg = _next(cmd, parent)
            if msg is None or msg[0] == "stop":
                break
            kind, key = msg[0], msg[1]
            if kind == "init":
                backend.init("cpu", msg[2], threads=1, fast_math=msg[3], quiet=True)
            elif kind == "open":
                cfg, out_dir, method, renderer = msg[2:]
                try:
                    # the interpolator is a pure function of its input (its kernels compile once); the
                    # renderer is new per method, as in a run without the worker (a figure keeps state)
                    sinks[key] = frames.FrameSink(None, cfg, out_dir, method, renderer, make_interp=interp)
                    res.put(("opened", key, None))
                except Exception as exc:
                    res.put(("opened", key, _portable(exc)))
            elif kind == "paths" and key in sinks:
                sinks[key].paths = msg[2]
            elif kind == "frame" and key in sinks and not abort.is_set():
                try:
                    sinks[key].draw(msg[2], sinks[key].method)
                except TisphError as exc:  # an output it cannot write: the run stops at its next output
                    res.put(("error", key, _portable(exc)))
                    with contextlib.suppress(Exception):
                        sinks.pop(key).close()
            elif kind == "close":
                sink = sinks.pop(key, None)
                if sink is not None:
                    sink.close()
                res.put(("closed", key, sink.stills if sink else {}, sink.frames if sink else 0))
    except SystemExit:
        pass
    except BaseException as exc:  # the worker itself broke: the run goes on without frames
        res.put(("failed", f"{type(exc).__name__}: {' '.join(str(exc).split())}"))
    finally:
        for sink in sinks.values():
            with contextlib.suppress(BaseException):
                sink.close()
        with contextlib.suppress(Exception):
            sys.stderr.flush()
