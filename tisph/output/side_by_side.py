"""Methods side by side: the methods of one command run at the same time, each in its own worker process.

Why: the methods of a command are independent runs, and on a small CPU one process per method uses the cores
better than one run after another on all of them. On the 2-core machine the project is built on (an AMD EPYC
VM, 2026-12-24), a two-thread run of the main job's n = 81 steps only 1.3x faster than a one-thread run over
the whole job (stepping classic + riemann + riemann-paper 64 s against 83 s: the threads of a pass wait for
each other, and a VM's cores do not run in lockstep; a pass's time varies 2-3x from step to step on two
threads, not on one), while two one-thread processes side by side each keep 95 % of their speed alone.
So here each method gets max(1, threads // methods) threads (`threads`: --threads or every usable core), and
the work of three methods fills two cores (docs/performance.md, "Methods side by side").

The results are the same bits as one after another: every pass gathers each particle's own neighbours in a
fixed order, the reductions are minima or integer sums, and a run's sums do not depend on the thread count
(tests/test_side_by_side.py compares the snapshots). Each worker is a spawned process (never a fork of a
process that may run Taichi) that starts its own Taichi runtime (backend.init: the one ti.init of that
process, with the run's precision and fast-math), runs `output.run.run_method` with its frames drawn in that
process (frames.FrameSink; the cores are full, so a frame worker would only take their time) and sends back
its progress and its result (the Simulation stays in the worker).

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

MIN_PARTICLES = 2000   # auto mode: below this, a worker's start (~1.5 s: Python, Taichi, its runtime) is not
                       # repaid (the tests' tiny runs take a second or two a method)
TICK_S = 0.25          # how often this process checks that its workers are alive
PROGRESS_S = 0.5       # how often a worker reports its progress
STOP_WAIT_S = 120      # how long a stop waits for the workers to end their runs and close their files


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
    at most `workers` at a time, started in the order given; `fp`, `fast_math`: backend.init's. Returns the result dicts of run_method in the order of
    `methods` (without "sim"; "stills" from each method's frames). `announce(res)` is called as each ends."""
    import multiprocessing as mp
    ctx = mp.get_context("spawn")
    msgs, stop = ctx.Queue(), ctx.Event()
    todo = list(enumerate(methods))
    procs, results, error = {}, [None] * len(methods), None
    bars = _Bars(methods, cfg_of(methods[0]).t_end, progress)

    def start_next():
        k, method = todo.pop(0)
        p = ctx.Process(target=_work, name=f"tisph-{method}",
                        args=(k, str(scene.path), cfg_of(method), method, str(out_dir), renderer_name, fp, fast_math,
                              threads, msgs, stop, os.getpid()))
        p.start()
        procs[k] = p

    def handle(msg):
        nonlocal error
        kind, k = msg[0], msg[1]
        if kind == "progress":
            bars.update(k, msg[2], msg[3])
            return
        procs.pop(k).join(timeout=10)
        bars.close(k)
        if kind == "done":
            results[k] = msg[2]
            if announce is not None:
                announce(msg[2])
        elif kind == "error" and error is None:
            error = msg[2]
        elif kind == "crash" and error is None:
            print(msg[2], file=sys.stderr, end="")
            error = TisphError(f"{methods[k]}: its worker process raised {msg[3]} (traceback above)")
        if error is not None:
            stop.set()

    try:
        while todo and len(procs) < workers:
            start_next()
        while procs:
            try:
                handle(msgs.get(timeout=TICK_S))
            except queue.Empty:
                for k, p in list(procs.items()):
                    if not p.is_alive() and k in procs:
                        _drain(msgs, handle, procs, k)
                        if k in procs:  # it ended without a word (killed, out of memory, a crash in Taichi)
                            procs.pop(k)
                            bars.close(k)
                            if error is None:
                                error = TisphError(f"{methods[k]}: its worker process ended with exit code "
                                                   f"{p.exitcode} before its result; the outputs it wrote are kept")
                            stop.set()
            if error is None:
                while todo and len(procs) < workers:
                    start_next()
            else:
                todo.clear()
    except KeyboardInterrupt:
        stop.set()
        _wait_for(procs, msgs, handle)
        raise
    finally:
        bars.close_all()
        for p in procs.values():  # only after an error above: they were asked to stop
            p.join(timeout=STOP_WAIT_S)
            if p.is_alive():
                p.terminate()
    if error is not None:
        raise error
    return results


def _drain(msgs, handle, procs, k):
    """Read what worker k sent before it ended (its last message may still be in the pipe)."""
    deadline = time.monotonic() + 2.0
    while k in procs and time.monotonic() < deadline:
        try:
            handle(msgs.get(timeout=0.1))
        except queue.Empty:
            pass


def _wait_for(procs, msgs, handle):
    """After a stop: let every worker end its run and close its files (their messages are read meanwhile)."""
    deadline = time.monotonic() + STOP_WAIT_S
    while procs and time.monotonic() < deadline:
        try:
            handle(msgs.get(timeout=TICK_S))
        except queue.Empty:
            for k, p in list(procs.items()):
                if not p.is_alive():
                    _drain(msgs, handle, procs, k)
                    procs.pop(k, None)
        except KeyboardInterrupt:  # a second Ctrl-C: stop waiting
            break


class _Bars:
    """One progress bar per method on a terminal (tqdm, one line each), none elsewhere."""

    def __init__(self, methods, t_end, enabled):
        self.bars = {}
        if not enabled or not sys.stderr.isatty():
            return
        from tqdm import tqdm
        width = max(len(m) for m in methods)
        for k, m in enumerate(methods):
            self.bars[k] = tqdm(total=t_end, desc=m.ljust(width), unit="s(sim)", file=sys.stderr, leave=False,
                                position=k, mininterval=0.5,
                                bar_format="{desc}: {percentage:3.0f}%|{bar}| t={n:.4g}/{total:.4g} "
                                           "[{elapsed}<{remaining}{postfix}]")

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


def _work(k, scene_path, cfg, method, out_dir, renderer_name, fp, fast_math, threads, msgs, stop, parent):
    """Worker k: run `method` and send ("progress", k, t, steps) now and then and one last message:
    ("done", k, result), ("error", k, TisphError) or ("crash", k, traceback text, exception name)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a terminal's Ctrl-C: this process's parent decides
    sink = None
    try:
        from .. import backend
        from ..reports import run_reports
        from ..scene import load_scene
        from .run import run_method
        backend.init("cpu", fp, threads=threads, quiet=True, fast_math=fast_math)
        scene = load_scene(scene_path)
        sink = run_reports.frame_sink(scene, cfg, out_dir, method, renderer_name)
        last = [0.0]

        def on_step(sim):
            now = time.monotonic()
            if now - last[0] < PROGRESS_S:
                return
            last[0] = now
            if stop.is_set() or os.getppid() != parent:
                raise KeyboardInterrupt  # ends the run as an interrupt does (run_method records it)
            msgs.put(("progress", k, float(sim.t), int(sim.steps)))

        try:
            res = run_method(scene, cfg, method, out_dir, frame_sink=sink, progress=False, on_step=on_step)
        finally:
            if sink is not None:
                sink.close()
        res.pop("sim", None)
        res["stills"] = sink.stills if sink is not None else {}
        msgs.put(("done", k, res))
    except KeyboardInterrupt:
        msgs.put(("stopped", k))
    except TisphError as exc:
        msgs.put(("error", k, exc))
    except BaseException as exc:  # a bug: its traceback goes to the user
        msgs.put(("crash", k, traceback.format_exc(), type(exc).__name__))
