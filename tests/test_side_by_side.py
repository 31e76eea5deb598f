"""Methods side by side in worker processes (tisph/output/side_by_side.py): the same bits and files as one
after another, a physics failure stops only its own method, Ctrl-C stops every worker with its files closed,
and the plan (when to run side by side, how many threads each) follows its rules."""
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tisph.output.side_by_side import MIN_PARTICLES, plan
from tisph.output.video import probe

from support import interrupt_after

ROOT = Path(__file__).resolve().parent.parent
IMPLOSION = str(ROOT / "scenes" / "implosion.py")
TUBE = str(ROOT / "scenes" / "riemann_1d.py")


def tisph(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "tisph", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


def no_partial_files(root):
    return not [p for p in Path(root).rglob("*") if p.is_file() and (".tmp" in p.name or p.name.startswith("."))]


# ---------------------------------------------------------------- the plan
def test_plan_runs_side_by_side_only_where_it_pays():
    three = ["classic", "riemann", "riemann-paper"]
    # auto: one worker per method, the cores (or --threads) shared among them, at least one thread each
    assert plan(None, three, "cpu", MIN_PARTICLES, 2) == (3, 1)
    assert plan(None, three, "cpu", 6561, 16) == (3, 5)
    assert plan(None, three[:2], "cpu", 6561, 8) == (2, 4)
    # auto stays in this process for one method, a small run, one core, a GPU backend, a live window, a restart
    assert plan(None, three[:1], "cpu", 6561, 2) is None
    assert plan(None, three, "cpu", MIN_PARTICLES - 1, 2) is None
    assert plan(None, three, "cpu", 6561, 1) is None
    assert plan(None, three, "vulkan", 6561, 2) is None and plan(None, three, "cuda", 6561, 2) is None
    assert plan(None, three, "cpu", 6561, 2, live=True) is None
    assert plan(None, three, "cpu", 6561, 2, restart=True) is None
    # --jobs: at most that many workers, whatever the size; 1 is one after another
    assert plan(2, three, "cpu", 10, 2) == (2, 1)
    assert plan(5, three, "cpu", 10, 6) == (3, 2)
    assert plan(1, three, "cpu", 6561, 2) is None


# ---------------------------------------------------------------- the same results
def test_side_by_side_gives_the_bits_and_files_of_one_after_another(tmp_path):
    # Given a two-method implosion run one after another (--jobs 1) and side by side (--jobs 2)
    common = [IMPLOSION, "--methods", "riemann", "classic", "--n", "21", "--t-end", "0.03", "--frames", "3",
              "--set", "res=48", "stills=0.02"]
    seq = tisph(*common, "--jobs", "1", "--out", tmp_path / "seq")
    par = tisph(*common, "--jobs", "2", "--out", tmp_path / "par")
    assert seq.returncode == 0 and par.returncode == 0, (seq.stderr, par.stderr)
    assert "side by side (2 processes" in par.stderr and "side by side" not in seq.stderr
    # Then every snapshot holds the same bits (each pass gathers in a fixed order, whatever the threads)
    snaps = sorted((tmp_path / "seq").rglob("snapshot_*.npz"))
    assert len(snaps) == 2 * 3
    for path in snaps:
        a, b = np.load(path), np.load(tmp_path / "par" / path.relative_to(tmp_path / "seq"))
        for key in a.files:
            assert np.array_equal(a[key], b[key]), (path.name, key)
    # and the same files are written: stills with the same pixels, MP4s of the same frame count, the report
    names = sorted(p.relative_to(tmp_path / "seq") for p in (tmp_path / "seq").rglob("*") if p.is_file())
    assert names == sorted(p.relative_to(tmp_path / "par") for p in (tmp_path / "par").rglob("*") if p.is_file())
    for name in names:
        if name.suffix == ".png" and name.parts[0] == "stills":
            assert (tmp_path / "seq" / name).read_bytes() == (tmp_path / "par" / name).read_bytes(), name
        if name.suffix == ".mp4":
            assert probe(tmp_path / "seq" / name)[0] == probe(tmp_path / "par" / name)[0] == 4, name
    rows = {k: json.loads((tmp_path / k / "summary.json").read_text()) for k in ("seq", "par")}
    assert [(r["method"], r["steps"], r["energy_drift"]) for r in rows["seq"]] == \
           [(r["method"], r["steps"], r["energy_drift"]) for r in rows["par"]]
    # the side-by-side runs say that their wall times were shares of the machine (summary and meta.json)
    assert [r["side_by_side"] for r in rows["seq"]] == [None, None]
    assert [r["side_by_side"]["workers"] for r in rows["par"]] == [2, 2]
    assert json.loads((tmp_path / "par" / "riemann" / "meta.json").read_text())["side_by_side"]["workers"] == 2
    assert no_partial_files(tmp_path)


def test_a_physics_failure_side_by_side_stops_only_its_method(tmp_path):
    # Given the strong shock tube, which breaks classic at step 1 and which riemann runs (README, stability)
    res = tisph(TUBE, "--set", "problem=strong-shock", "--methods", "classic", "riemann", "--n", "100",
                "--t-end", "0.002", "--jobs", "2", "--quiet", "--out", tmp_path)
    # Then the command exits 1 with the failure's one line, classic keeps its failed snapshot and riemann
    # completes with its last snapshot and the tube's report (both methods, in order)
    assert res.returncode == 1 and "Traceback" not in res.stderr, res.stderr
    line = [ln for ln in res.stderr.splitlines() if "run failed" in ln]
    assert len(line) == 1 and "classic" in line[0] and "particle" in line[0]
    assert (tmp_path / "classic" / "snapshot_failed.npz").is_file()
    done = json.loads((tmp_path / "riemann" / "meta.json").read_text())
    assert done["failure"] is None and done["t_final"] == pytest.approx(0.002)
    assert [r["method"] for r in json.loads((tmp_path / "metrics.json").read_text())] == ["classic", "riemann"]


@pytest.mark.parametrize("to_group", [True, False], ids=["terminal-ctrl-c", "signal-to-the-command"])
def test_ctrl_c_stops_every_worker_and_closes_their_mp4s(tmp_path, to_group):
    # Given a two-method run side by side, When SIGINT reaches the whole process group (a terminal's Ctrl-C)
    # or the command alone (kill -INT)
    out = tmp_path / "out"
    send = (lambda p: os.killpg(p.pid, signal.SIGINT)) if to_group else (lambda p: p.send_signal(signal.SIGINT))
    proc, err, alive = interrupt_after(
        [sys.executable, "-m", "tisph", IMPLOSION, "--methods", "riemann", "classic", "--n", "11", "--t-end",
         "0.5", "--frames", "50", "--set", "res=32", "stills=", "--quiet", "--jobs", "2", "--out", str(out)],
        out / "riemann" / "snapshot_0002.npz", send, cwd=ROOT, start_new_session=True)
    assert alive, "the run ended before the interrupt could be sent, twice"
    # Then it exits 130 with one line, each method's run is recorded as interrupted, and its MP4s decode:
    # riemann's hold the frames it had sent (at least its first); classic's, if it had sent one (it may still
    # have been compiling, or waiting for a free frame slot)
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert "interrupted" in err.strip().splitlines()[-1]
    for method in ("riemann", "classic"):
        meta = json.loads((out / method / "meta.json").read_text())
        assert meta.get("interrupted") is True and meta["t_final"] < 0.5, method
        for field in ("pressure", "density"):
            mp4 = out / f"{method}_{field}.mp4"
            if method == "riemann" or mp4.exists():
                assert probe(mp4)[0] >= 1, (method, field)
    assert not (out / "riemann" / "snapshot_0049.npz").exists()
    assert no_partial_files(out)


def test_jobs_that_cannot_apply_are_a_note_not_a_silent_change(tmp_path):
    # Given --jobs 2 with --live (the window shows the runs of this process) and no display
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    res = subprocess.run([sys.executable, "-m", "tisph", IMPLOSION, "--methods", "riemann", "classic", "--n", "11",
                          "--t-end", "0.01", "--frames", "1", "--renderer", "none", "--live", "--jobs", "2",
                          "--out", str(tmp_path)], capture_output=True, text=True, timeout=300, cwd=ROOT, env=env)
    # Then both methods run, one after another, and a note says why
    assert res.returncode == 0, res.stderr
    assert "--jobs 2: the methods run one after another (--live" in res.stderr
    assert "side by side (" not in res.stderr
    assert (tmp_path / "riemann" / "snapshot_0000.npz").is_file() and (tmp_path / "classic" / "snapshot_0000.npz").is_file()


def test_an_output_error_in_a_worker_is_one_line_and_keeps_the_outputs(tmp_path):
    # Given a side-by-side run in which riemann cannot write its second snapshot (a directory holds its name)
    (tmp_path / "riemann" / "snapshot_0001.npz").mkdir(parents=True)
    res = tisph(IMPLOSION, "--methods", "riemann", "classic", "--n", "21", "--t-end", "0.05", "--frames", "5",
                "--set", "res=32", "stills=", "--jobs", "2", "--quiet", "--out", tmp_path)
    # Then the command ends with exit 1 and the error's one line, riemann's first snapshot whole, no partial file
    assert res.returncode == 1 and "Traceback" not in res.stderr, res.stderr
    last = res.stderr.strip().splitlines()[-1]
    assert "cannot write snapshot" in last and "snapshot_0001.npz" in last and "kept" in last
    assert float(np.load(tmp_path / "riemann" / "snapshot_0000.npz")["t"]) == pytest.approx(0.01)  # its first output
    assert no_partial_files(tmp_path)
