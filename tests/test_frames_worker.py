"""The frame worker (tisph/output/frame_worker.py): the frames it draws are the in-process renderer's, it
closes its MP4s on a failed run, on Ctrl-C and when it dies, and its queue is bounded (the run waits)."""
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import imageio.v2 as iio
import numpy as np
import pytest

from tisph.cli import main
from tisph.output.video import probe

from support import interrupt_after

ROOT = Path(__file__).resolve().parent.parent
IMPLOSION = str(ROOT / "scenes" / "implosion.py")
# two methods, so that the worker's second method (its interpolator kept from the first) is compared too
TINY = [IMPLOSION, "--methods", "riemann", "classic", "--n", "11", "--t-end", "0.04", "--frames", "4", "--quiet",
        "--set", "res=32", "stills=0.02"]


def run_cli(capsys, *args):
    code = main([str(a) for a in args])
    return code, capsys.readouterr().err


def decoded(path):
    """Every frame of an MP4, as one uint8 array (n, H, W, 3)."""
    reader = iio.get_reader(str(path), format="FFMPEG")
    try:
        return np.stack([np.asarray(f) for f in reader])
    finally:
        reader.close()


def no_partial_files(root):
    return not [p for p in Path(root).rglob("*") if ".partial" in p.name]


def test_worker_frames_are_the_in_process_frames(capsys, tmp_path):
    # Given the same tiny two-method implosion drawn by the worker and in this process
    assert run_cli(capsys, *TINY, "--out", tmp_path / "worker")[0] == 0
    assert run_cli(capsys, *TINY, "--out", tmp_path / "inproc", "--frames-in-process")[0] == 0
    # Then every still and report figure has the same PNG bytes, every MP4 decodes to the same pixels
    pngs = sorted(p.relative_to(tmp_path / "inproc") for p in (tmp_path / "inproc").rglob("*.png"))
    assert len(pngs) == 4 + 4  # 2 methods x 2 fields at t = 0.02, figures 5-8
    for rel in pngs:
        assert (tmp_path / "worker" / rel).read_bytes() == (tmp_path / "inproc" / rel).read_bytes(), rel
    mp4s = sorted(p.name for p in (tmp_path / "inproc").glob("*.mp4"))
    assert mp4s == sorted(p.name for p in (tmp_path / "worker").glob("*.mp4")) and len(mp4s) == 4
    for name in mp4s:
        a, b = decoded(tmp_path / "worker" / name), decoded(tmp_path / "inproc" / name)
        assert a.shape[0] == 5 and np.array_equal(a, b), name   # t = 0 and 4 output times
    assert no_partial_files(tmp_path)


FAILING = '''
"""A 1e6 pressure jump (a run built to fail with classic SPH; tests/test_failure.py)."""
import numpy as np
from tisph.config import SimConfig
from tisph.scene import InitialState
CONFIG = SimConfig(dim=2, box_lo=(0.0, 0.0), box_hi=(1.0, 1.0), walls=(True, True), n=24,
                   method="classic", methods=("classic",), t_end=0.002, frames=20,
                   options=dict(p_range="0,1", rho_range="0,2", stills="", res=48))
def initial_state(cfg):
    n = cfg.n
    ax = (np.arange(n) + 0.5) / n
    x = np.stack([a.ravel() for a in np.meshgrid(ax, ax, indexing="ij")], axis=1)
    p = np.where(x[:, 0] < 0.5, 1.0, 1e-6)
    return InitialState(x=x, v=np.zeros_like(x), m=np.full(n * n, 1.0 / n**2), rho=np.ones(n * n),
                        p=p, h=np.full(n * n, 1.3 / n))
'''


def test_worker_closes_its_mp4s_when_the_run_fails(capsys, tmp_path):
    # Given a run that breaks after a few output times, its frames drawn by the worker
    scene = tmp_path / "slabs.py"
    scene.write_text(FAILING)
    code, err = run_cli(capsys, scene, "--out", tmp_path / "out", "--quiet")
    # Then it fails with its report, and both MP4s are closed under their names and decode to one frame per
    # diagnostics row (t = 0 and every output time reached before the failure), no temporary file left
    assert code == 1 and "run failed" in err, err
    rows = np.atleast_1d(np.genfromtxt(tmp_path / "out" / "classic" / "diagnostics.csv", delimiter=",",
                                       names=True))
    for field in ("pressure", "density"):
        n_frames, _ = probe(tmp_path / "out" / f"classic_{field}.mp4")
        assert n_frames == len(rows) >= 2
    assert no_partial_files(tmp_path)


# ---------------------------------------------------------------- the worker through its API
@pytest.fixture
def tiny_states():
    """(cfg, states): the tiny implosion's config and 6 states (t = 0.01 k) of its initial particles."""
    from tisph.scene import load_scene
    scene = load_scene(IMPLOSION)
    cfg = scene.resolve([("n", 11)])
    init = scene.initial(cfg)
    base = dict(x=np.asarray(init.x, float), m=np.asarray(init.m, float), rho=np.asarray(init.rho, float),
                h=np.asarray(init.h, float), p=np.asarray(init.p, float))
    return cfg, [dict(base, t=0.01 * k, p=base["p"] * (1 + 0.1 * k)) for k in range(6)]


def _worker(cfg, out):
    from tisph.output.frame_worker import FrameWorker
    worker = FrameWorker()
    worker.configure("f64", True)
    out.mkdir()
    return worker, worker.sink(cfg, out, "riemann", "mpl")


def test_the_queue_is_bounded_and_the_run_waits(tiny_states, tmp_path):
    from tisph.output.frame_worker import AHEAD
    cfg, states = tiny_states
    worker, sink = _worker(cfg, tmp_path / "out")
    try:
        sink.start("riemann")
        sink.frame(None, "riemann", states[0])   # waits until the worker has opened the sink
        # Given a worker that lags (stopped), When the run hands it more frames than the queue holds
        os.kill(worker.process.pid, signal.SIGSTOP)
        sent = []
        th = threading.Thread(target=lambda: [sent.append(sink.frame(None, "riemann", s)) for s in states[1:]])
        th.start()
        th.join(3.0)
        # Then the run waits (at most AHEAD frames queued, one maybe in the worker's hands), and goes on
        # when the worker does
        assert th.is_alive() and len(sent) <= AHEAD + 1
        os.kill(worker.process.pid, signal.SIGCONT)
        th.join(60)
        assert not th.is_alive() and len(sent) == len(states) - 1
        worker.finish()
    finally:
        os.kill(worker.process.pid, signal.SIGCONT)
        worker.shutdown()
    for field in ("pressure", "density"):
        assert probe(tmp_path / "out" / f"riemann_{field}.mp4")[0] == len(states)


def test_a_worker_that_dies_is_one_warning_and_keeps_what_decodes(tiny_states, tmp_path, capsys):
    cfg, states = tiny_states
    out = tmp_path / "out"
    worker, sink = _worker(cfg, out)
    sink.start("riemann")
    for s in states[:3]:
        sink.frame(None, "riemann", s)
    # Given a worker that has written frames (its temporary MP4s hold them), When it is killed
    deadline = time.monotonic() + 60
    while len(list(out.glob(".riemann_*.partial.mp4"))) < 2:
        assert time.monotonic() < deadline, "the worker wrote no frame within 60 s"
        time.sleep(0.05)
    time.sleep(1.0)
    os.kill(worker.process.pid, signal.SIGKILL)
    worker.process.join(10)
    # Then the next frames say so once, the run's calls go on without error,
    for s in states[3:]:
        sink.frame(None, "riemann", s)
    sink.close()
    worker.finish()
    worker.shutdown()
    warnings = [ln for ln in capsys.readouterr().err.splitlines() if "warning" in ln]
    assert len(warnings) == 1 and "frame worker stopped" in warnings[0] and "run" in warnings[0], warnings
    # and the MP4s it was writing are kept under their names with the frames that decode, no temporary file
    for field in ("pressure", "density"):
        assert probe(out / f"riemann_{field}.mp4")[0] >= 1
    assert no_partial_files(out)


def test_a_worker_that_cannot_start_leaves_the_frames_to_this_process(cpu64, tiny_states, tmp_path, capsys):
    from tisph.output.frame_worker import FrameWorker
    cfg, states = tiny_states
    out = tmp_path / "out"
    out.mkdir()
    # Given a worker whose Taichi runtime cannot start (a precision no backend has)
    worker = FrameWorker()
    worker.configure("f99", True)
    sink = worker.sink(cfg, out, "riemann", "mpl")
    sink.start("riemann")
    # When the run hands it its frames
    for s in states:
        sink.frame(None, "riemann", s)
    sink.close()
    worker.finish()
    worker.shutdown()
    # Then one warning says so, and this process drew every frame (both MP4s hold all of them)
    warnings = [ln for ln in capsys.readouterr().err.splitlines() if "warning" in ln]
    assert len(warnings) == 1 and "could not start" in warnings[0] and "this process" in warnings[0], warnings
    for field in ("pressure", "density"):
        assert probe(out / f"riemann_{field}.mp4")[0] == len(states)
    assert no_partial_files(out)


def test_ctrl_c_in_a_terminal_closes_the_workers_mp4s(tmp_path):
    # Given a run in its own process group (a terminal), When Ctrl-C reaches the whole group (the worker too)
    out = tmp_path / "out"
    proc, err, alive = interrupt_after(
        [sys.executable, "-m", "tisph", IMPLOSION, "--method", "riemann", "--n", "11", "--t-end", "0.5",
         "--frames", "50", "--set", "res=32", "stills=", "--quiet", "--out", str(out)],
        out / "riemann" / "snapshot_0002.npz", lambda p: os.killpg(p.pid, signal.SIGINT), cwd=ROOT,
        start_new_session=True)
    assert alive, "the run ended before the interrupt could be sent, twice"
    # Then the run exits 130 with one line, and both MP4s are closed and decode (the worker ignored the
    # signal, drew the frames it had and closed its files), no temporary file left
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert "interrupted" in err.strip().splitlines()[-1]
    for field in ("pressure", "density"):
        assert probe(out / f"riemann_{field}.mp4")[0] >= 3
    assert no_partial_files(out)
