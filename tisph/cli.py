"""`python -m tisph SCENE [options]`: run a scene with one or more methods and write its outputs.

Errors in the input (unknown keys, names, backends, non-physical states or settings, an unusable output
directory, a restart file of another run) print one line and exit with 2; a run that fails (physics.md
§10) or cannot write its outputs is reported, its outputs kept, the other methods still run (after a
physics failure), and the exit code is 1; Ctrl-C exits with 130 and keeps the outputs written so far.
stdout carries only tisph's own results (Taichi's banner goes to stderr; `--quiet` hides it).
"""
import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

from .errors import ConfigError, OutputError, SimulationFailure, TisphError
from .scene import SCENES_DIR


def build_parser():
    from .backend import ARCHS
    from .physics.methods import METHODS
    p = argparse.ArgumentParser(prog="tisph", description="Traditional and Riemann SPH for shocks, on Taichi.")
    p.add_argument("scene", nargs="?", help="path of a scene module, e.g. scenes/implosion.py")
    p.add_argument("--list", action="store_true", help="list the scenes and exit")
    p.add_argument("--method", choices=list(METHODS), help="run one method")
    p.add_argument("--methods", nargs="+", choices=list(METHODS), metavar="NAME",
                   help=f"run several methods side by side ({', '.join(METHODS)})")
    p.add_argument("--arch", "--backend", dest="arch", default="cpu", choices=list(ARCHS),
                   help="Taichi backend (default cpu); --backend is the same option")
    p.add_argument("--fp", default="f64", help="precision: f32 or f64 (default f64)")
    p.add_argument("--threads", type=int, default=None, help="CPU threads, >= 1 (default: all cores)")
    p.add_argument("--n", type=int, help="resolution (the scene's meaning)")
    p.add_argument("--t-end", type=float, help="end time")
    p.add_argument("--frames", type=int, help="number of output times (frames)")
    p.add_argument("--max-steps", type=int, help="stop cleanly after this many steps (not a failure: exit 0, "
                   "the outputs and the report are at the stop time, and a note says the run stopped early)")
    p.add_argument("--renderer", default="mpl", help="frame renderer for 2D scenes: mpl, tiui, none")
    p.add_argument("--out", help="output directory (default renders/<scene>)")
    p.add_argument("--set", action="append", nargs="+", default=[], metavar="KEY=VALUE",
                   help="override config keys, several after one --set (lists written a,b: "
                        "--set h_mode=adaptive eta_h=1.5 methods=classic,riemann)")
    p.add_argument("--restart", help="continue from a snapshot .npz written by an earlier run of this scene")
    p.add_argument("--quiet", action="store_true", help="no progress bar, table or Taichi banner")
    p.add_argument("--frames-in-process", action="store_true", help="draw the frames of 2D scenes in this "
                   "process between time steps (slower; the same frames) instead of a worker process that draws "
                   "them while the run steps on")
    p.add_argument("--jobs", type=int, default=None, help="methods run side by side in up to this many worker "
                   "processes, the cores shared among them (default: one per method on the CPU for runs of 2000 "
                   "particles or more; 1: one after another in this process; the same results)")
    p.add_argument("--live", action="store_true", help="show the running simulation in a window (needs a "
                   "display; without one the run goes on headless)")
    return p


def list_scenes(directory=SCENES_DIR):
    from .scene import load_scene
    lines = []
    for path in sorted(Path(directory).glob("*.py")):
        try:
            lines.append(f"{str(path):32s} {load_scene(path).summary}")
        except TisphError as exc:
            lines.append(f"{str(path):32s} (cannot load: {exc})")
    return "\n".join(lines)


def check_renderer(name):
    from .render import RENDERERS
    if name not in RENDERERS:
        raise ConfigError(f"unknown renderer {name!r}; choose one of {', '.join(RENDERERS)}")


def set_items(args):
    """The --set items, flattened (each --set takes one or more key=value)."""
    return [item for group in args.set for item in (group if isinstance(group, list) else [group])]


def resolve_config(scene, args):
    overrides = set_items(args)
    for key, val in (("n", args.n), ("t_end", args.t_end), ("frames", args.frames),
                     ("max_steps", args.max_steps)):
        if val is not None:
            overrides.append((key, val))
    return scene.resolve(overrides)


def choose_methods(cfg, args, snapshot=None):
    """The methods to run: --methods, --method, --set methods=..., --set method=..., the restart file's
    method, or the scene's methods; names checked against tisph.physics.methods.METHODS."""
    from .physics.methods import METHODS
    from .physics.kernels import KERNELS
    given = {str(item).split("=", 1)[0].strip() for item in set_items(args)}
    if {"method", "methods"} <= given:
        raise ConfigError("--set method and --set methods both given: use one")
    if args.methods and args.method:
        raise ConfigError("--method and --methods both given: use one")
    flag = args.methods or ([args.method] if args.method else None)
    via_set = list(cfg.methods) if "methods" in given else [cfg.method] if "method" in given else None
    if flag and via_set and flag != via_set:
        raise ConfigError(f"--method(s) {','.join(flag)} and --set {'methods' if 'methods' in given else 'method'}"
                          f"={','.join(via_set)} disagree: use one")
    methods = flag or via_set
    if methods is None:
        methods = [str(snapshot["method"])] if snapshot is not None else list(cfg.methods)
    for m in methods:
        if m not in METHODS:
            raise ConfigError(f"unknown method {m!r}; choose one of {', '.join(METHODS)}")
    if len(set(methods)) != len(methods):
        raise ConfigError(f"a method is listed twice: {','.join(methods)}")
    if cfg.kernel not in KERNELS:
        raise ConfigError(f"unknown kernel {cfg.kernel!r}; choose one of {', '.join(KERNELS)}")
    return methods


def prepare_out(path, methods, given):
    """Create the output directory (and one per method) and check it is writable; else one ConfigError."""
    p = Path(path)
    what = f"--out {p}" if given else f"output directory {p}"
    if p.exists() and not p.is_dir():
        raise ConfigError(f"{what} is a file, not a directory")
    for parent in p.parents:
        if parent.exists() and not parent.is_dir():
            raise ConfigError(f"{what}: {parent} is a file, not a directory")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"{what}: cannot create the directory ({exc.strerror or exc})") from None
    for m in methods:
        if (p / m).exists() and not (p / m).is_dir():
            raise ConfigError(f"{what}: {p / m} is a file, not a directory")
    try:
        with tempfile.NamedTemporaryFile(dir=p, prefix=".tisph-write-test-"):
            pass
    except OSError as exc:
        raise ConfigError(f"{what} is not writable ({exc.strerror or exc})") from None
    return p


def note(msg):
    print(f"tisph: note: {msg}", file=sys.stderr)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    from . import backend
    try:
        backend.import_taichi(quiet="--quiet" in argv)  # its banner on stderr, before any module imports it
        args = build_parser().parse_args(argv)
        return _main(args)
    except SimulationFailure as exc:
        print(f"tisph: run failed: {exc}", file=sys.stderr)
        return 1
    except OutputError as exc:
        print(f"tisph: run stopped: {exc}; the outputs written before are kept", file=sys.stderr)
        return 1
    except TisphError as exc:
        print(f"tisph: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tisph: interrupted; outputs written so far are kept", file=sys.stderr)
        return 130


def _main(args):
    from . import backend
    from .output import frames
    from .output.run import prepare_restart
    from .output.writers import load_snapshot
    from .physics.eos import IdealGas
    from .scene import load_scene
    frames.reset_video()
    if args.list:
        print(list_scenes())
        return 0
    if not args.scene:
        raise ConfigError("no scene given; try `python -m tisph --list`")
    backend.check_threads(args.threads)
    backend.parse_fp(args.fp)
    check_renderer(args.renderer)  # a bad name fails before any Taichi work
    scene = load_scene(args.scene)
    cfg = resolve_config(scene, args)
    snapshot = load_snapshot(args.restart) if args.restart else None
    methods = choose_methods(cfg, args, snapshot)
    if snapshot is not None and len(methods) != 1:
        raise ConfigError("--restart continues one run: give its method with --method")
    renderer_name = args.renderer if cfg.dim == 2 else "none"
    past, off = frames.still_problems(cfg)
    initial = scene.initial(cfg)  # NumPy only: a bad initial state is one line before Taichi starts
    initial.validated(cfg, IdealGas(cfg.gamma))
    if snapshot is not None:
        prepare_restart(snapshot, scene, dataclasses.replace(cfg, method=methods[0]), methods[0], initial)
    if args.jobs is not None and args.jobs < 1:
        raise ConfigError(f"--jobs must be a whole number >= 1, not {args.jobs}")
    from .output.side_by_side import plan
    side = plan(args.jobs, methods, args.arch, len(initial.m), args.threads, live=args.live,
                restart=snapshot is not None)
    if side is None and args.jobs is not None and args.jobs > 1 and len(methods) > 1:
        why = ("side by side runs on the CPU backend only" if args.arch != "cpu" else
               "--live shows the runs in this process" if args.live else "one method")
        note(f"--jobs {args.jobs}: the methods run one after another ({why})")
    out_dir = prepare_out(args.out or Path("renders") / scene.name, methods, args.out is not None)
    worker = None
    if renderer_name != "none" and not args.frames_in_process and side is None:
        from .output.frame_worker import FrameWorker
        worker = FrameWorker()  # starts now: its imports overlap this process's Taichi start and compiles
    try:
        return _run(args, scene, cfg, methods, snapshot, renderer_name, past, off, out_dir, worker, side)
    finally:
        if worker is not None:
            worker.shutdown()


def _run(args, scene, cfg, methods, snapshot, renderer_name, past, off, out_dir, worker, side):
    from . import backend
    from .output.run import run_method
    from .reports import run_reports
    from .core.sums import fast_math_for
    if side is None:
        info = backend.init(args.arch, args.fp, threads=args.threads, quiet=args.quiet,
                            fast_math=fast_math_for(cfg.sums))
        how = ""
    else:  # each worker starts its own Taichi runtime; this one only draws the frames (output/side_by_side.py)
        info = dict(arch=args.arch, fp=f"f{backend.parse_fp(args.fp)}")
        how = (f", side by side ({side[0]} processes, {side[1]} thread{'s' if side[1] > 1 else ''} each; "
               f"--jobs 1: one after another)")
    if worker is not None:
        worker.configure(info["fp"], info["fast_math"])
    if not args.quiet:
        print(f"tisph: {scene.name} on {info['arch']} ({info['fp']}), methods: {', '.join(methods)}{how}",
              file=sys.stderr)
    if renderer_name != "none" and (past or off):
        figs = " and figures 5-8" if scene.hook("REPORT") == "implosion" else ""
        why = []
        if past:
            why.append(f"{', '.join(f'{s:g}' for s in past)} after t_end = {cfg.t_end:g}")
        if off:
            why.append(f"{', '.join(f'{s:g}' for s in off)} not among the {cfg.frames} output times")
        note(f"no stills{figs} at still time(s) {'; '.join(why)} (still times are set with --set stills=a,b "
             f"and must be output times)")
    live = None
    if args.live:
        from .render.live import open_live
        live = open_live(scene, cfg, quiet=args.quiet)
    results, failed, sinks = [], [], []

    def announce(res):
        if res["failure"] is not None:
            failed.append(res)
            print(f"tisph: {res['failure']}; outputs so far kept in {out_dir / res['method']}", file=sys.stderr)
        elif not args.quiet:
            print(f"tisph: {res['method']}: {res['steps']} steps in {res['wall_s']:.2f} s "
                  f"(+{res['setup_s']:.2f} s setup/compile)", file=sys.stderr)

    if side is not None:
        from .output.side_by_side import run_side_by_side
        results = run_side_by_side(scene, lambda m: dataclasses.replace(cfg, method=m), methods, out_dir,
                                   renderer_name=renderer_name, fp=info["fp"], fast_math=fast_math_for(cfg.sums),
                                   workers=side[0], threads=side[1], progress=not args.quiet, announce=announce)
    try:
        for method in (methods if side is None else []):  # side by side: they ran above
            mcfg = dataclasses.replace(cfg, method=method)
            if worker is not None:
                sink = worker.sink(mcfg, out_dir, method, renderer_name)
            else:
                sink = run_reports.frame_sink(scene, mcfg, out_dir, method, renderer_name)
            try:
                res = run_method(scene, mcfg, method, out_dir, frame_sink=sink, restart=snapshot,
                                 progress=not args.quiet, on_step=live.hook(method) if live else None)
            finally:
                if sink is not None:
                    sink.close()
            res["stills"] = sink.stills if sink is not None else {}
            sinks.append((res, sink))
            results.append(res)
            announce(res)
        if worker is not None:  # the worker may still draw the last frames: the report needs its stills
            worker.finish()
            for res, sink in sinks:
                res["stills"] = sink.stills
    finally:
        if live is not None:
            live.close()
    try:
        run_reports.report(scene, cfg, results, out_dir, quiet=args.quiet)
    except (TisphError, KeyboardInterrupt):
        raise
    except Exception as exc:  # a metric the report cannot evaluate never loses the run's outputs
        why = " ".join(str(exc).split()) or "(no message)"
        print(f"tisph: warning: the {scene.hook('REPORT')} report could not be completed "
              f"({type(exc).__name__}: {why}); the runs' snapshots and diagnostics are complete", file=sys.stderr)
    stopped = [r for r in results if r["stopped"]]
    if stopped:
        at = ", ".join(f"{r['method']} at t = {r['state']['t']:.6g}" for r in stopped)
        note(f"the run stopped early at max_steps = {cfg.max_steps} ({at}, of t_end = {cfg.t_end:g}): the "
             f"snapshots, figures and tables are at the stop time")
    return 1 if failed else 0
