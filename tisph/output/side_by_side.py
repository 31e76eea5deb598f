"""Methods side by side: the methods of one command run at the same time, each in its own worker process.

Why: the methods of a command are independent runs, and on a small CPU one process per method uses the cores
better than one run after another on all of them. On the 2-core machine the project is built on (an AMD EPYC
VM, 2026-12-24), a two-thread run of the main job's n = 81 steps only 1.3x faster than a one-thread run over
the whole job (stepping classic + riemann + riemann-paper 64 s against 83 s: the threads of a pass wait for
each other, and a VM's cores do not run in lockstep; a pass's time varies 2-3x from step to step on two
threads, not on one), while two one-thread processes side by side each keep 95 % of their speed alone.
So here each method gets max(1, threads // methods) threads (`threads`: --threads or every usable core), and
the work of three methods fills two cores (docs/performance.md §2f: the main job 82 -> 57.5-68 s, median 63).

The results are the same bits as one after another: every pass gathers each particle's own neighbours in a
fixed order, the reductions are minima or integer sums, and a run's sums do not depend on the thread count
(tests/test_side_by_side.py compares the snapshots). Each worker is a spawned process (never a fork of a
process that may run Taichi) that starts its own Taichi runtime (backend.init: the one ti.init of that
process, with the run's precision and fast-math), runs `output.run.run_method` and sends back its progress,
its frames' states and its result (the Simulation stays in the worker). This process draws every method's
frames (frames.FrameSink on its own one-thread Taichi runtime, started only for that, with the run's precision
and fast-math, as the frame worker of output/frame_worker.py does): one matplotlib and one interpolator for the
command instead of one per worker (2026-12-24, the main job: 62 s with the frames drawn in each worker, 57.5-59
s drawn here; docs/performance.md §2f). A worker waits before sending a frame while SLOTS x workers frames
wait to be drawn, so memory stays flat. Ctrl-C is taken here between messages, never inside a frame's drawing.

What a user sees is what a run one after another gives: one progress bar per method (on a terminal), a line
per method as it ends, the same files, the same report. A physics failure stops its own method (its outputs
kept) and the others go on; an output that cannot be written, or a worker that ends without a result, stops the
others at their next step (their outputs so far kept, their MP4s closed) and is raised here. Ctrl-C: the
workers ignore SIGINT (a terminal sends it to the whole process group); this process asks them to stop, and
each ends its run at its next step as an interrupted run does (meta.json records it, MP4s closed) and exits.
A worker whose parent has gone stops the same way.
"""
import os
import queue
import signal
import sys
import time
import traceback

from ..errors import TisphError
from .frames import STATE_KEYS

MIN_PARTICLES = 2000   # auto mode: below this, a worker's start (~1.5 s: Python, Taichi, its runtime) is not
                       # repaid (the tests' tiny runs take a second or two a method)
TICK_S = 0.25          # how often this process checks that its workers are alive
PROGRESS_S = 0.5       # how often a worker reports its progress
STOP_WAIT_S = 120      # how long a stop waits for the workers to end their runs and close their files
SLOTS = 2              # frames sent per worker and not yet drawn, at most


def usable_cores():
    """The CPU cores this process may run on (its affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


def plan(jobs, methods, arch, n_particles, threads, *, live=False, restart=False):
    """(workers, threads per worker) for `methods`, or None to run them one after another in this process.
    `jobs`: None (auto) or a whole number >= 1 (the most workers). Auto runs side by side on the CPU with
    several methods, a run of at least MIN_PARTICLES particles and at least 2 cores (or threads); a live
    window or a restart always runs in this process (the window is this process's; a restart is one method)."""
    if live or restart or len(methods) < 2 or arch != "cpu":
        return None
    budget = threads or usable_cores()
    if jobs is None:
        if n_particles < MIN_PARTICLES or budget < 2:
            return None
        workers = len(methods)
    else:
        workers = min(int(jobs), len(methods))
    if workers < 2:
        return None
    return workers, max(1, budget // workers)


def run_side_by_side(scene, cfg_of, methods, out_dir, *, renderer_name, fp, fast_math, workers, threads,
                     progress=True, announce=None):
    """Run `methods` (`cfg_of(method)`: the config of each) in worker processes of `threads` threads each,
    at most `workers` at a time, started in the order given (`fp`, `fast_math`: backend.init's). Returns the
    result dicts of run_method in the order of `methods` (without "sim"; "stills" from each method's frames).
    `announce(res)` is called as each ends."""
    import multiprocessing as mp
    ctx = mp.get_context("spawn")
    msgs, stop = ctx.Queue(), ctx.Event()
    todo = list(enumerate(methods))
    procs, results, error = {}, [None] * len(methods), None
    frames = _FrameHost(scene, cfg_of, methods, out_dir, renderer_name, fp, fast_math)
    slots = ctx.BoundedSemaphore(SLOTS * workers) if frames.on else None
    bars = _Bars(methods, cfg_of(methods[0]).t_end, progress)

    def start_next():
        k, method = todo.pop(0)
        p = ctx.Process(target=_work, name=f"tisph-{method}",
                        args=(k, str(scene.path), cfg_of(method), method, str(out_dir), frames.on, fp, fast_math,
                              dict(workers=workers, threads=threads), msgs, stop, slots, os.getpid()))
        p.start()
        procs[k] = p

    def ended(k):  # worker k has ended (its last message read, or none came)
        procs.pop(k).join(timeout=10)
        bars.close(k)
        frames.close(k)

    def poll():
        """Handle one message, or after TICK_S without one, the workers that ended without a last message."""
        nonlocal error
        try:
            handle(msgs.get(timeout=TICK_S))
            return
        except queue.Empty:
            pass
        for k, p in list(procs.items()):
            if p.is_alive() or k not in procs:
                continue
            deadline = time.monotonic() + 2.0  # its last message may still be in the pipe
            while k in procs and time.monotonic() < deadline:
                try:
                    handle(msgs.get(timeout=0.1))
                except queue.Empty:
                    pass
            if k in procs:  # it ended without a word (killed, out of memory, a crash in Taichi)
                ended(k)
                error = error or TisphError(f"{methods[k]}: its worker process ended with exit code "
                                            f"{p.exitcode} before its result; the outputs it wrote are kept")
                stop.set()

    def handle(msg):
        nonlocal error
        kind, k = msg[0], msg[1]
        if kind == "progress":
            bars.update(k, msg[2], msg[3])
            return
        if kind in ("fstart", "frame", "fclose"):
            try:
                frames.handle(kind, k, msg[2])
            except TisphError as exc:  # an output that cannot be written: every run stops
                error = error or exc
                stop.set()
            finally:
                if kind == "frame":
                    slots.release()
            return
        ended(k)
        if kind == "done":
            msg[2]["stills"] = frames.stills(k)
            results[k] = msg[2]
            if announce is not None:
                with bars.writing():
                    announce(msg[2])
        elif kind == "error" and error is None:
            error = msg[2]
        elif kind == "crash" and error is None:
            print(msg[2], file=sys.stderr, end="")
            error = TisphError(f"{methods[k]}: its worker process raised {msg[3]} (traceback above)")
        elif kind == "stopped" and error is None:  # asked to stop (an interrupt here), or it lost this process
            error = TisphError(f"{methods[k]}: its run stopped before its end; the outputs it wrote are kept")
        if error is not None:
            stop.set()

    # Ctrl-C is taken between messages, never inside a frame's drawing (a KeyboardInterrupt raised inside
    # Taichi's kernel compilation comes out as a TaichiSyntaxError, and the frame would be lost as a warning)
    sigint = _DeferredInterrupt(stop)
    try:
        while todo and len(procs) < workers:
            start_next()
        while procs:
            sigint.check()
            poll()
            if error is None:
                while todo and len(procs) < workers:
                    start_next()
            else:
                todo.clear()
    except KeyboardInterrupt:
        # every worker ends its run and closes its files; the frames already sent are drawn (at most SLOTS a
        # worker); a second Ctrl-C stops waiting
        stop.set()
        deadline = time.monotonic() + STOP_WAIT_S
        while procs and time.monotonic() < deadline and sigint.count < 2:
            poll()
        raise
    finally:
        sigint.restore()
        bars.close_all()
        frames.close_all()
        for p in procs.values():  # only after an error above: they were asked to stop
            p.join(timeout=STOP_WAIT_S)
            if p.is_alive():
                p.terminate()
    if error is not None:
        raise error
    return results


class _DeferredInterrupt:
    """SIGINT, while installed (the main thread only), counts and asks the workers to stop; `check()` raises
    the KeyboardInterrupt at a point of this process's choosing."""

    def __init__(self, stop):
        import threading
        self.count, self.stop, self.old = 0, stop, None
        if threading.current_thread() is threading.main_thread() and \
                signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:  # an ignored SIGINT stays ignored
            self.old = signal.signal(signal.SIGINT, self._on_signal)

    def _on_signal(self, signum, frame):
        self.count += 1
        self.stop.set()

    def check(self):
        if self.count:
            raise KeyboardInterrupt

    def restore(self):
        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)
            self.old = None


class _FrameHost:
    """The frames of every method, drawn in this process (see the module docstring); `on` False: none (a 1D or
    3D scene, or renderer none)."""

    def __init__(self, scene, cfg_of, methods, out_dir, renderer_name, fp, fast_math):
        self.methods = methods
        self.on = renderer_name != "none" and cfg_of(methods[0]).dim == 2
        self.sinks, self._stills = {}, {}
        if self.on:
            from .. import backend
            from .frames import FrameSink, shared_interp
            backend.init("cpu", fp, threads=1, quiet=True, fast_math=fast_math)
            # made now (matplotlib's import and figures) while the workers start, not at their first frame
            interp = shared_interp()
            for k, method in enumerate(methods):
                self.sinks[k] = FrameSink(scene, cfg_of(method), out_dir, method, renderer_name, make_interp=interp)

    def handle(self, kind, k, arg):
        if kind == "fclose":
            self.close(k)
        elif k not in self.sinks:
            return
        elif kind == "fstart":
            self.sinks[k].start(self.methods[k], restart_t=arg)
        elif kind == "frame":
            self.sinks[k].draw(arg, self.methods[k])

    def close(self, k):
        sink = self.sinks.pop(k, None)
        if sink is not None:
            sink.close()
            self._stills[k] = sink.stills

    def stills(self, k):
        return self._stills.get(k, {})

    def close_all(self):
        for k in list(self.sinks):
            self.close(k)


class _ForwardSink:
    """A worker's frame sink (the interface run_method uses: start, frame, close, stills): it sends each
    frame's state to the command's process, which draws it (_FrameHost)."""

    def __init__(self, k, msgs, slots, stop, parent):
        self.k, self.msgs, self.slots, self.stop, self.parent = k, msgs, slots, stop, parent
        self.stills = {}  # the command's process keeps them

    def start(self, method, restart_t=None):
        self.msgs.put(("fstart", self.k, restart_t))

    def frame(self, sim, method, state=None):
        st = state if state is not None else sim.state()
        while not self.slots.acquire(timeout=TICK_S):  # the drawing lags: wait (memory stays flat)
            if self.stop.is_set() or os.getppid() != self.parent:
                return  # no one to draw it: the run stops at its next step (on_step)
        self.msgs.put(("frame", self.k, {key: st[key] for key in STATE_KEYS}))

    def close(self):
        self.msgs.put(("fclose", self.k, None))


class _Bars:
    """One progress bar per method on a terminal (tqdm, one line each), none elsewhere."""

    def __init__(self, methods, t_end, enabled):
        from .run import progress_bar
        width = max(len(m) for m in methods)
        bars = {k: progress_bar(t_end, m.ljust(width), enabled, position=k) for k, m in enumerate(methods)}
        self.bars = {k: b for k, b in bars.items() if b is not None}

    def writing(self):
        """A context in which lines printed to stderr do not overwrite the bars (tqdm clears and redraws them)."""
        import contextlib
        if not self.bars:
            return contextlib.nullcontext()
        from tqdm import tqdm
        return tqdm.external_write_mode(file=sys.stderr)

    def update(self, k, t, steps):
        bar = self.bars.get(k)
        if bar is not None:
            bar.update(t - bar.n)
            bar.set_postfix_str(f"steps={steps}", refresh=False)

    def close(self, k):
        bar = self.bars.pop(k, None)
        if bar is not None:
            bar.close()

    def close_all(self):
        for k in list(self.bars):
            self.close(k)


def _work(k, scene_path, cfg, method, out_dir, frames_on, fp, fast_math, share, msgs, stop, slots, parent):
    """Worker k: run `method` and send ("progress", k, t, steps) now and then and one last message:
    ("done", k, result), ("error", k, TisphError) or ("crash", k, traceback text, exception name)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a terminal's Ctrl-C: this process's parent decides
    sink = None
    try:
        from .. import backend
        from ..scene import load_scene
        from .run import run_method
        backend.init("cpu", fp, threads=share["threads"], quiet=True, fast_math=fast_math)
        scene = load_scene(scene_path)
        sink = _ForwardSink(k, msgs, slots, stop, parent) if frames_on else None
        last = [0.0]

        def on_step(sim):  # after every step: a stop is seen within one step (~2 us a call)
            if stop.is_set() or os.getppid() != parent:
                raise KeyboardInterrupt  # ends the run as an interrupt does (run_method records it)
            now = time.monotonic()
            if now - last[0] >= PROGRESS_S:
                last[0] = now
                msgs.put(("progress", k, float(sim.t), int(sim.steps)))

        try:
            res = run_method(scene, cfg, method, out_dir, frame_sink=sink, progress=False, on_step=on_step,
                             side_by_side=share)
        finally:
            if sink is not None:
                sink.close()
        res.pop("sim", None)
        res["stills"] = {}  # the command's process adds its stills (it drew them)
        msgs.put(("done", k, res))
    except KeyboardInterrupt:
        msgs.put(("stopped", k))
    except TisphError as exc:
        msgs.put(("error", k, exc))
    except BaseException as exc:  # a bug: its traceback goes to the user
        msgs.put(("crash", k, traceback.format_exc(), type(exc).__name__))
