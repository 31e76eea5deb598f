"""A user's first hour (issue 12): every bad input, fault and interrupt ends in ONE line naming the problem
(exit 2 bad input, 1 a failed run, 130 an interrupt) or in correct behaviour, and nothing written before
is lost: every .npz loads, every MP4 decodes, every JSON is valid JSON, no temporary file is left.

Most cases call `tisph.cli.main([...])` in this process (tiny runs; each call restarts Taichi through
backend.init); the cases that need a process of their own (the banner on stdout, the ffmpeg executable,
Ctrl-C, a time step that underflows) run `python -m tisph`.
"""
import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from support import interrupt_after

from tisph.cli import build_parser, main

ROOT = Path(__file__).resolve().parent.parent
TUBE = str(ROOT / "scenes" / "shock_tube.py")
IMPLOSION = str(ROOT / "scenes" / "implosion.py")
TINY_TUBE = [TUBE, "--n", "50", "--t-end", "0.01", "--quiet"]
TINY_IMPLOSION = [IMPLOSION, "--method", "riemann", "--n", "11", "--t-end", "0.02", "--frames", "2", "--quiet",
                  "--set", "res=32", "stills="]


# ---------------------------------------------------------------- helpers
def cli(capsys, *args):
    """(exit code, stderr) of tisph.cli.main(args) in this process (argparse errors exit through SystemExit)."""
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err


def tisph(*args, env=None, timeout=300, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "tisph", *map(str, args)], capture_output=True, text=True,
                          env=env, cwd=cwd, timeout=timeout)


def last_line(err):
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert lines, "nothing on stderr"
    return lines[-1]


def one_line(code, err, expected_code, *words):
    """The exit code, no traceback, and stderr's last line names the problem (all `words`, any case)."""
    assert code == expected_code, err
    assert "Traceback" not in err, err
    line = last_line(err)
    for w in words:
        assert w.lower() in line.lower(), err
    return line


def _no_nan(text):
    raise ValueError(f"{text} in JSON")


def intact(root):
    """Every output under root is whole: .npz load, MP4s decode, JSON parses strictly, no temporary file."""
    from tisph.output.video import probe
    found = dict(npz=0, mp4=0, json=0)
    for f in Path(root).rglob("*"):
        if not f.is_file():
            continue
        assert ".partial" not in f.name and not f.name.startswith(".tisph-write-test"), f
        if f.suffix == ".npz":
            with np.load(f) as z:
                assert "x" in z.files and z["x"].size > 0, f
            found["npz"] += 1
        elif f.suffix == ".mp4":
            assert probe(f)[0] > 0, f
            found["mp4"] += 1
        elif f.suffix == ".json":
            json.loads(f.read_text(), parse_constant=_no_nan)
            found["json"] += 1
    return found


TINY = '''
    """A tiny 1D tube (bad-input tests)."""
    import numpy as np
    from tisph.config import SimConfig
    from tisph.scene import InitialState
    CONFIG = SimConfig(dim=1, box_lo=(0.0,), box_hi=(1.0,), walls=(True,), n=20, t_end=0.01,
                       methods=("riemann",))
    def initial_state(cfg):
        n = cfg.n
        x = (np.arange(n) + 0.5) / n
        v = np.zeros((n, 1))
        m = np.full(n, 1.0 / n)
        PATCH
        return InitialState(x=x[:, None], v=v, m=m, rho=np.ones(len(m)), p=np.where(x < 0.5, 1.0, 0.1))
    '''


def tiny_scene(tmp_path, patch="pass", extra=""):
    path = tmp_path / "scene.py"
    path.write_text(textwrap.dedent(TINY).replace("PATCH", patch) + textwrap.dedent(extra))
    return path


# ---------------------------------------------------------------- already handled classes
@pytest.mark.parametrize("args,code,words", [
    ([TUBE, "--set", "bogus=1"], 2, ["unknown key 'bogus'"]),
    ([TUBE, "--method", "sph"], 2, ["invalid choice: 'sph'"]),
    ([TUBE, "--set", "method=sph"], 2, ["unknown method 'sph'"]),
    ([TUBE, "--set", "kernel=gauss"], 2, ["unknown kernel 'gauss'"]),
    ([TUBE, "--arch", "metal"], 2, ["invalid choice: 'metal'"]),
    ([TUBE, "--fp", "f16"], 2, ["unknown precision"]),
    ([TUBE, "--renderer", "povray"], 2, ["unknown renderer 'povray'"]),
    ([TUBE, "--set", "layout=diagonal"], 2, ["unknown layout 'diagonal'"]),
    ([TUBE, "--set", "gradients=later"], 2, ["gradients must be one of lagged, pass", "'later'"]),
    ([ROOT / "scenes" / "nowhere.py"], 2, ["not found"]),
])
def test_names_and_keys(capsys, tmp_path, args, code, words):
    one_line(*cli(capsys, *args, "--out", tmp_path / "out", "--quiet"), code, *words)
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").rglob("meta.json"))


def test_non_physical_initial_state(capsys, tmp_path):
    scene = tiny_scene(tmp_path, extra='''
        _orig = initial_state
        def initial_state(cfg):
            st = _orig(cfg)
            st.p = np.where(st.x[:, 0] < 0.5, 1.0, -0.1)
            return st
        ''')
    one_line(*cli(capsys, scene, "--out", tmp_path / "out", "--quiet"), 2, "non-physical initial state",
             "has p = -0.1")


def test_unavailable_backend(capsys, tmp_path):
    code, err = cli(capsys, *TINY_TUBE, "--arch", "cuda", "--out", tmp_path)
    if code == 0:
        pytest.skip("a CUDA device is present here")
    one_line(code, err, 2, "backend 'cuda' is not available")
    assert not list(tmp_path.rglob("meta.json"))  # nothing ran on another backend


def test_physics_failure_keeps_outputs(capsys, tmp_path):
    # the 1e5 pressure jump breaks classic at step 1 (README, "Stability where methods fail")
    code, err = cli(capsys, ROOT / "scenes" / "riemann_1d.py", "--set", "problem=strong-shock", "--method",
                    "classic", "--n", "100", "--quiet", "--out", tmp_path)
    assert code == 1 and "Traceback" not in err, err
    line = [ln for ln in err.splitlines() if "run failed" in ln][0]
    for word in ("classic", "step", "t =", "particle", "has"):
        assert word in line
    assert (tmp_path / "classic" / "snapshot_failed.npz").is_file()
    assert intact(tmp_path)["npz"] >= 1


def test_two_runs_and_a_restart_into_a_new_directory_are_bitwise_equal(capsys, tmp_path):
    common = [*TINY_TUBE, "--method", "riemann", "--frames", "2"]
    assert cli(capsys, *common, "--out", tmp_path / "a")[0] == 0
    assert cli(capsys, *common, "--out", tmp_path / "b")[0] == 0
    snap0 = tmp_path / "a" / "riemann" / "snapshot_0000.npz"
    assert cli(capsys, *common, "--out", tmp_path / "c", "--restart", snap0)[0] == 0
    final = {k: np.load(tmp_path / k / "riemann" / "snapshot_0001.npz") for k in "abc"}
    for key in ("x", "v", "u", "rho", "a", "du", "t", "step"):
        assert np.array_equal(final["a"][key], final["b"][key]), key
        assert np.array_equal(final["a"][key], final["c"][key]), key


# ---------------------------------------------------------------- restart (rows 1-4 of the table)
@pytest.fixture(scope="module")
def snapshots(tmp_path_factory):
    """Snapshots of a tiny tube (n = 50) and a tiny implosion (n = 11, with MP4s), in their run directories."""
    root = tmp_path_factory.mktemp("snaps")
    assert main([*TINY_TUBE, "--method", "riemann", "--frames", "2", "--out", str(root / "tube")]) == 0
    assert main([*TINY_IMPLOSION, "--out", str(root / "implosion")]) == 0
    return root


@pytest.mark.parametrize("case,words", [
    ("other_scene", ["does not belong to this run", "scene 'implosion' (this run: 'shock_tube')", "dim 2"]),
    ("other_box", ["does not belong to this run", "box_hi (0.3, 0.3) (this run: (0.6, 0.6))"]),
    ("other_n", ["does not belong to this run", "n 50 (this run: 60)"]),
    ("other_method", ["does not belong to this run", "method 'riemann' (this run: 'classic')"]),
    ("random_bytes", ["is not a tisph snapshot"]),
    ("empty", ["is not a tisph snapshot", "empty"]),
    ("missing", ["not found"]),
    ("older", ["written by an older tisph", "lacks w", "from t = 0"]),
])
def test_restart_from_a_file_of_another_run(capsys, tmp_path, snapshots, case, words):
    tube_snap = snapshots / "tube" / "riemann" / "snapshot_0000.npz"
    imp_snap = snapshots / "implosion" / "riemann" / "snapshot_0000.npz"
    bad = tmp_path / "bad.npz"
    args = {
        "other_scene": [*TINY_TUBE, "--restart", imp_snap],
        "other_box": [*TINY_IMPLOSION, "--set", "geometry=full", "--restart", imp_snap],
        "other_n": [*TINY_TUBE, "--n", "60", "--restart", tube_snap],
        "other_method": [*TINY_TUBE, "--method", "classic", "--restart", tube_snap],
        "random_bytes": [*TINY_TUBE, "--restart", bad],
        "empty": [*TINY_TUBE, "--restart", bad],
        "missing": [*TINY_TUBE, "--restart", tmp_path / "nowhere.npz"],
        "older": [*TINY_TUBE, "--restart", bad],
    }[case]
    if case == "random_bytes":
        bad.write_bytes(np.random.default_rng(1).bytes(4096))
    elif case == "empty":
        bad.write_bytes(b"")
    elif case == "older":  # a snapshot from before the energy-exact kicks: no w
        with np.load(tube_snap) as z:
            np.savez(bad, **{k: z[k] for k in z.files if k != "w"})
    before = {p: p.read_bytes() for p in snapshots.rglob("*") if p.is_file()}
    one_line(*cli(capsys, *args, "--out", tmp_path / "out"), 2, *words)
    assert not list(tmp_path.rglob("meta.json"))  # refused before anything ran
    assert {p: p.read_bytes() for p in snapshots.rglob("*") if p.is_file()} == before


def test_restart_into_the_runs_own_directory_continues_it(capsys, tmp_path):
    from tisph.output.video import probe
    out = tmp_path / "run"
    args = [*TINY_IMPLOSION, "--out", out]
    assert cli(capsys, *args)[0] == 0
    csv0 = (out / "riemann" / "diagnostics.csv").read_text()
    mp4 = {f: f.read_bytes() for f in out.glob("*.mp4")}
    assert len(mp4) == 2 and all(probe(f)[0] == 3 for f in mp4)
    # When the run restarts from its first snapshot into the same directory (the method from the snapshot)
    code, err = cli(capsys, *[a for a in args if a not in ("--method", "riemann")], "--restart",
                    out / "riemann" / "snapshot_0000.npz")
    assert code == 0, err
    # Then diagnostics.csv is continued: the rows before the restart are kept, and the continuation is
    # the original run's bit for bit, so the file is the same
    assert (out / "riemann" / "diagnostics.csv").read_text() == csv0
    # and the earlier MP4s are untouched, the restart's own (t = 0.02 only) lie beside them, and say so
    assert all(f.read_bytes() == b for f, b in mp4.items())
    new = sorted(set(out.glob("*.mp4")) - set(mp4))
    assert [f.name for f in new] == ["riemann_density_from_t0.01.mp4", "riemann_pressure_from_t0.01.mp4"]
    assert all(probe(f)[0] == 1 for f in new)
    assert "beside the earlier ones" in err
    # and the earlier meta.json is kept inside the new one
    meta = json.loads((out / "riemann" / "meta.json").read_text())
    assert meta["restart"].endswith("snapshot_0000.npz") and meta["previous_runs"][0]["steps"] > 0
    intact(out)


def test_restart_with_other_output_times_keeps_the_earlier_snapshots(capsys, tmp_path):
    # Given a run with snapshots at t = 0.005, 0.01, 0.015, 0.02
    args = [*TINY_TUBE, "--method", "riemann", "--t-end", "0.02", "--out", tmp_path]
    assert cli(capsys, *args, "--frames", "4")[0] == 0
    before = {f: f.read_bytes() for f in (tmp_path / "riemann").glob("snapshot_*.npz")}
    assert len(before) == 4
    # When it restarts from t = 0.005 into its own directory with 2 output times (0.01, 0.02)
    code, err = cli(capsys, *args, "--frames", "2", "--restart", tmp_path / "riemann" / "snapshot_0000.npz")
    assert code == 0, err
    # Then no earlier snapshot is replaced (snapshot_0000 would be t = 0.01 now): the new ones lie beside
    assert all(f.read_bytes() == b for f, b in before.items())
    new = sorted(f.name for f in (tmp_path / "riemann").glob("snapshot_*.npz") if f not in before)
    assert new == ["snapshot_0000_from_t0.005.npz", "snapshot_0001_from_t0.005.npz"]
    assert float(np.load(tmp_path / "riemann" / new[1])["t"]) == 0.02
    assert "snapshots of the earlier run at other times are kept" in err
    intact(tmp_path)


# ---------------------------------------------------------------- --set, physical knobs (rows 5-8, 15-17)
def test_set_method_runs_that_method(capsys, tmp_path):
    assert cli(capsys, *TINY_TUBE, "--set", "method=classic", "--out", tmp_path)[0] == 0
    assert (tmp_path / "classic" / "meta.json").is_file() and not (tmp_path / "riemann").exists()
    assert json.loads((tmp_path / "metrics.json").read_text())[0]["method"] == "classic"


def test_set_methods_takes_a_list(capsys, tmp_path):
    assert cli(capsys, *TINY_TUBE, "--set", "methods=riemann,classic", "--out", tmp_path)[0] == 0
    assert [r["method"] for r in json.loads((tmp_path / "metrics.json").read_text())] == ["riemann", "classic"]


def test_several_keys_after_one_set(capsys, tmp_path):
    # the README's own example
    assert cli(capsys, *TINY_TUBE, "--method", "riemann", "--set", "h_mode=adaptive", "eta_h=1.5", "--out",
               tmp_path)[0] == 0
    cfg = json.loads((tmp_path / "riemann" / "meta.json").read_text())["config"]
    assert cfg["h_mode"] == "adaptive" and cfg["eta_h"] == 1.5


@pytest.mark.parametrize("args,words", [
    (["--t-end", "nan"], ["t_end must be a finite number > 0, not nan"]),
    (["--t-end", "-1"], ["t_end must be"]),
    (["--set", "eta_h=inf"], ["eta_h must be", "inf"]),
    (["--set", "gamma=nan"], ["gamma must be a finite number > 1"]),
    (["--set", "gamma=0.5"], ["gamma must be"]),
    (["--set", "alpha=-5"], ["alpha must be a finite number >= 0, not -5"]),
    (["--set", "beta=nan"], ["beta must be"]),
    (["--set", "cfl=2"], ["cfl must be"]),
    (["--set", "eta_h=-1"], ["eta_h must be"]),
    (["--set", "max_steps=-1"], ["max_steps must be a whole number >= 1"]),
    (["--max-steps", "0"], ["max_steps must be"]),
    (["--n", "0"], ["n must be"]),
    (["--frames", "-2"], ["frames must be"]),
    (["--set", "n=1.5"], ["n='1.5' is not an integer"]),
    (["--threads", "-3"], ["threads must be a whole number >= 1, not -3"]),
    (["--threads", "0"], ["threads must be"]),
    (["--set", "methods=classic,classic"], ["a method twice"]),
    (["--set", "h_mode"], ["expected key=value"]),
])
def test_non_physical_knobs_are_bad_input(capsys, tmp_path, args, words):
    one_line(*cli(capsys, *TINY_TUBE, *args, "--out", tmp_path), 2, *words)
    assert not list(tmp_path.rglob("meta.json"))


@pytest.mark.parametrize("n", [1, 2])
def test_tube_too_small(capsys, tmp_path, n):
    one_line(*cli(capsys, TUBE, "--n", n, "--quiet", "--out", tmp_path), 2, f"n = {n} is too small",
             "use n >= 3")


def test_max_steps_is_a_clean_stop_with_a_note(capsys, tmp_path):
    assert "not a failure" in build_parser().format_help()
    code, err = cli(capsys, *TINY_TUBE, "--method", "riemann", "--max-steps", "2", "--out", tmp_path)
    assert code == 0, err
    assert "stopped early at max_steps = 2" in last_line(err) and "at the stop time" in last_line(err)
    meta = json.loads((tmp_path / "riemann" / "meta.json").read_text())
    assert meta["steps"] == 2 and meta["stopped"] and meta["failure"] is None
    intact(tmp_path)


def test_stills_past_the_end_are_named(capsys, tmp_path):
    code, err = cli(capsys, IMPLOSION, "--method", "riemann", "--n", "11", "--t-end", "0.01", "--frames", "1",
                    "--set", "res=32", "--quiet", "--out", tmp_path)
    assert code == 0, err
    notes = [ln for ln in err.splitlines() if "no stills" in ln]
    assert len(notes) == 1 and "figures 5-8" in notes[0] and "0.2, 0.4, 0.6 after t_end = 0.01" in notes[0]
    assert not list(tmp_path.glob("fig*.png"))


@pytest.mark.parametrize("scene,opts,words", [
    (IMPLOSION, ["stills=a"], ["stills='a' is not a list of numbers"]),
    (IMPLOSION, ["p_range=1"], ["p_range must be two finite numbers"]),
    (IMPLOSION, ["h_factor=nan"], ["h_factor must be"]),
    (TUBE, ["h_const=0"], ["h_const must be"]),
])
def test_scene_options_are_checked(capsys, tmp_path, scene, opts, words):
    one_line(*cli(capsys, scene, "--quiet", "--out", tmp_path, "--set", *opts), 2, *words)


# ---------------------------------------------------------------- --out (row 11)
@pytest.mark.parametrize("case,words", [
    ("a_file", ["is a file, not a directory"]),
    ("under_a_file", ["is a file, not a directory"]),
    ("proc", ["cannot create the directory"]),
])
def test_out_that_cannot_be_a_directory(capsys, tmp_path, case, words):
    (tmp_path / "f").write_text("keep me")
    out = {"a_file": tmp_path / "f", "under_a_file": tmp_path / "f" / "sub", "proc": "/proc/x"}[case]
    one_line(*cli(capsys, *TINY_TUBE, "--out", out), 2, "--out", *words)
    assert (tmp_path / "f").read_text() == "keep me"


# ---------------------------------------------------------------- scene files (rows 13-14)
@pytest.mark.parametrize("case,words", [
    ("not_py", ["is not a Python file"]),
    ("raises_on_import", ["cannot be loaded", "ZeroDivisionError", "line 3"]),
    ("syntax_error", ["cannot be loaded", "SyntaxError"]),
    ("config_wrong_type", ["CONFIG is a dict, not a tisph.config.SimConfig"]),
    ("config_invalid", ["cannot be loaded", "gamma must be"]),
    ("returns_none", ["initial_state returned NoneType"]),
    ("initial_raises", ["initial_state raised KeyError"]),
    ("wrong_shape", ["v has shape (20, 2), expected (20, 1)"]),
    ("zero_particles", ["0 particles"]),
    ("x_nan", ["particle 3 has x = [nan]"]),
    ("v_nan", ["particle 4 has v = [nan]"]),
])
def test_bad_scene_files(capsys, tmp_path, case, words):
    body = {
        "raises_on_import": '"""raises"""\nimport numpy\nx = 1 / 0\n',
        "syntax_error": '"""bad"""\ndef (:\n',
        "config_wrong_type": '"""dict"""\nCONFIG = {"dim": 1}\ndef initial_state(cfg):\n    return None\n',
        "config_invalid": '"""nan"""\nfrom tisph.config import SimConfig\nCONFIG = SimConfig(gamma=float("nan"))\n'
                          'def initial_state(cfg):\n    return None\n',
    }
    patch = {
        "returns_none": "return None",
        "initial_raises": "cfg.options['nowhere']",
        "wrong_shape": "v = np.zeros((n, 2))",
        "zero_particles": "x, v, m = x[:0], v[:0], m[:0]",
        "x_nan": "x[3] = np.nan",
        "v_nan": "v[4] = np.nan",
    }
    if case == "not_py":
        path = tmp_path / "scene.txt"
        path.write_text(TINY)
    elif case in body:
        path = tmp_path / "scene.py"
        path.write_text(body[case])
    else:
        path = tiny_scene(tmp_path, patch[case])
    line = one_line(*cli(capsys, path, "--quiet", "--out", tmp_path / "out"), 2, *words)
    assert str(path.name) in line or case in ("wrong_shape", "zero_particles", "x_nan", "v_nan")
    assert not list(tmp_path.rglob("meta.json"))


# ---------------------------------------------------------------- outputs: atomic, and faults (rows 9-10)
def test_disk_full_while_writing_a_snapshot(capsys, tmp_path, monkeypatch):
    import tisph.output.writers as writers
    real = np.savez
    calls = []

    def savez(f, **data):  # the first snapshot is written, the second finds the disk full half-way
        calls.append(1)
        if len(calls) == 1:
            return real(f, **data)
        f.write(b"PK\x03\x04 half a snapshot")
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(writers.np, "savez", savez)
    code, err = cli(capsys, *TINY_TUBE, "--method", "riemann", "--frames", "2", "--out", tmp_path)
    one_line(code, err, 1, "cannot write snapshot", "snapshot_0001.npz", "No space left on device")
    monkeypatch.undo()
    # Then no truncated file is left under its name, and what was written before is whole
    assert not (tmp_path / "riemann" / "snapshot_0001.npz").exists()
    assert intact(tmp_path)["npz"] == 1


def test_missing_ffmpeg_stops_the_videos_not_the_run(tmp_path):
    env = dict(os.environ, IMAGEIO_FFMPEG_EXE=str(tmp_path / "no-ffmpeg"))
    res = tisph(*TINY_IMPLOSION, "--frames", "3", "--out", tmp_path / "out", env=env)
    assert res.returncode == 0 and "Traceback" not in res.stderr, res.stderr
    warnings = [ln for ln in res.stderr.splitlines() if "warning" in ln]
    assert len(warnings) == 1 and "no more MP4s" in warnings[0] and "no-ffmpeg" in warnings[0]
    assert len(list((tmp_path / "out" / "riemann").glob("snapshot_*.npz"))) == 3
    assert intact(tmp_path / "out")["mp4"] == 0
    # (and with --quiet, stdout carries nothing: the Taichi banner is not there either)
    assert res.stdout == ""


def test_dying_ffmpeg_keeps_what_decodes_and_the_run_goes_on(tmp_path):
    import imageio_ffmpeg
    # an ffmpeg whose files may not exceed 25 kB (as on a nearly full disk): it fails part-way
    exe = tmp_path / "ffmpeg"
    exe.write_text(f"#!/bin/sh\nulimit -f 50\nexec {imageio_ffmpeg.get_ffmpeg_exe()} \"$@\"\n")
    exe.chmod(0o755)
    env = dict(os.environ, IMAGEIO_FFMPEG_EXE=str(exe))
    res = tisph(IMPLOSION, "--method", "riemann", "--n", "11", "--t-end", "0.04", "--frames", "8", "--quiet",
                "--set", "res=32", "stills=", "--out", tmp_path / "out", env=env)
    assert res.returncode == 0 and "Traceback" not in res.stderr, res.stderr
    warnings = [ln for ln in res.stderr.splitlines() if "warning" in ln]
    assert len(warnings) == 1 and "MP4" in warnings[0] and "snapshots go on" in warnings[0], res.stderr
    assert len(list((tmp_path / "out" / "riemann").glob("snapshot_*.npz"))) == 8
    found = intact(tmp_path / "out")  # the MP4s that are there decode (the frames written before)
    assert found["npz"] == 8 and found["json"] >= 2


def test_ctrl_c_exits_130_and_keeps_outputs(tmp_path):
    out = tmp_path / "out"
    proc, err, alive = interrupt_after(
        [sys.executable, "-m", "tisph", IMPLOSION, "--method", "riemann", "--n", "11", "--t-end", "0.5",
         "--frames", "50", "--set", "res=32", "stills=", "--quiet", "--out", str(out)],
        out / "riemann" / "snapshot_0001.npz", lambda p: p.send_signal(signal.SIGINT), cwd=ROOT)
    assert alive, "the run ended before the interrupt could be sent, twice"
    one_line(proc.returncode, err, 130, "interrupted", "kept")
    found = intact(out)
    assert found["npz"] >= 2 and found["mp4"] == 2
    assert not (out / "riemann" / "snapshot_0049.npz").exists()  # it did stop early


def test_underflowing_time_step_is_a_failure(tmp_path):
    # gamma = 1e300 gives dt ~ 1e-152: without a check the run would take forever
    res = tisph(*TINY_TUBE, "--method", "riemann", "--set", "gamma=1e300", "--out", tmp_path, timeout=180)
    one_line(res.returncode, res.stderr, 1, "run failed", "dt")


# ---------------------------------------------------------------- stdout, diagnostics, drift (row 19)
@pytest.mark.parametrize("args", [["--help"], ["--list"]])
def test_no_taichi_banner_on_stdout(args):
    res = tisph(*args, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "[Taichi]" not in res.stdout and res.stdout.strip()
    assert "[Taichi] version" in res.stderr  # Taichi is imported (the method names), its banner on stderr


def test_a_diagnostic_that_raises_is_recorded_as_missing(capsys, tmp_path):
    # issue 11 item 3: a metric that cannot be evaluated never ends the run
    scene = tiny_scene(tmp_path, extra='''
        def symmetry_error(state):
            raise ValueError("two particles share the same position")
        ''')
    code, err = cli(capsys, scene, "--frames", "2", "--quiet", "--out", tmp_path / "out")
    assert code == 0, err
    warnings = [ln for ln in err.splitlines() if "warning" in ln]
    assert len(warnings) == 1 and "symmetry_error cannot be evaluated" in warnings[0]
    assert "two particles share the same position" in warnings[0] and "recorded as missing" in warnings[0]
    rows = (tmp_path / "out" / "riemann" / "diagnostics.csv").read_text().splitlines()
    assert rows[0].endswith(",symmetry_error") and len(rows) == 4 and all(r.endswith(",") for r in rows[1:])
    assert len(list((tmp_path / "out" / "riemann").glob("snapshot_*.npz"))) == 2


def test_energy_drift_is_metrics_relative_change():
    from tisph.analysis.metrics import relative_change
    rng = np.random.default_rng(0)
    for e0, e1 in [*rng.normal(size=(50, 2)), (0.0, 0.3), (2.0, 2.0), (-1.5, -1.4)]:
        old = abs(e1 - e0) / abs(e0) if e0 != 0 else abs(e1 - e0)  # output/run.py's former _drift
        assert relative_change(e0, e1) == old


def test_no_room_for_another_simulation_is_a_clear_error(cpu64, monkeypatch):
    # Given a process whose Taichi runtime holds nearly its limit of field trees (Taichi 1.7.4 crashes with a
    # segmentation fault past it: the bench's worker at its 99th point), here simulated by lowering the limit
    # to the trees already made plus fewer than a Simulation needs
    from taichi.lang import impl
    from tisph import backend
    from tisph.core.simulation import Simulation
    from tisph.errors import BackendError
    from tisph.scene import SCENES_DIR, load_scene
    used = impl.get_runtime().prog.get_snode_tree_size()
    monkeypatch.setattr(backend, "FIELD_TREES", used + backend.FIELD_TREES_PER_SIMULATION - 1)
    sc = load_scene(SCENES_DIR / "shock_tube.py")
    cfg = sc.resolve([("n", 40)])
    # Then a new Simulation is refused with an error that names the limit, before it allocates anything
    with pytest.raises(BackendError, match="field trees: no room for another Simulation"):
        Simulation(cfg, sc.initial_state(cfg))
    assert impl.get_runtime().prog.get_snode_tree_size() == used
