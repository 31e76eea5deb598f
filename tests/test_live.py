"""`--live`: a window on an X display (a private Xvfb here) while the run completes, and with no display one
clear line and a headless run.

The window test needs Xvfb and a Vulkan device for GGUI (Debian: xvfb, mesa-vulkan-drivers); where either is
missing it is skipped with the reason, unless TISPH_REQUIRE_VULKAN=1 (set by .ci/run), where it fails. The
headless tests run everywhere."""
import ctypes
import ctypes.util
import os
import select
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# .ci/run installs xvfb beside the Vulkan driver and sets this: there a missing Xvfb is a failure
REQUIRE = os.environ.get("TISPH_REQUIRE_VULKAN") == "1"
# a small implosion (about 170 steps, under a second) for the headless runs
RUN = [str(ROOT / "scenes" / "implosion.py"), "--method", "riemann", "--n", "21", "--t-end", "0.25",
       "--frames", "1", "--renderer", "none"]
# the window run: the window is updated every `every` steps, set so that drawing takes 4 % of the run time,
# so a run sees about 0.04 x run time / (cost of one update) updates. One update costs 20-100 ms here (more
# on a loaded machine), so a 0.3 s run could end before its first update (seen: "0 updates" in 0.31 s).
# To the canonical end time t = 2.5 the run takes ~1600 steps, 3-10 s: several updates even at 100 ms.
RUN_LIVE = [*RUN[:RUN.index("--t-end")], "--t-end", "2.5", *RUN[RUN.index("--t-end") + 2:]]


def _start_xvfb(*options):
    """(process, read end of its display pipe) of a private Xvfb, or a skip / failure where there is none."""
    exe = shutil.which("Xvfb")
    if exe is None:
        if REQUIRE:
            pytest.fail("TISPH_REQUIRE_VULKAN=1 but Xvfb is not installed")
        pytest.skip("Xvfb is not installed (Debian: xvfb)")
    rfd, wfd = os.pipe()
    proc = subprocess.Popen([exe, "-displayfd", str(wfd), "-screen", "0", "1024x768x24", "-nolisten", "tcp",
                             *options], pass_fds=(wfd,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(wfd)
    return proc, rfd


def _display_of(rfd):
    ready, _, _ = select.select([rfd], [], [], 30)
    number = os.read(rfd, 64).decode().strip() if ready else ""
    if not number:
        pytest.fail("Xvfb did not report a display within 30 s")
    return f":{number}"


@pytest.fixture(scope="module")
def xvfb():
    """A private X server; yields its DISPLAY (Xvfb picks a free display number and reports it)."""
    # -noreset: by default Xvfb resets when its last client disconnects, and a client that connects during the
    # reset is refused; the display probe below and the test's window poll connect and disconnect in turn
    # (the run itself holds a connection while it opens its window: render/live.py DisplayHold)
    proc, rfd = _start_xvfb("-noreset")
    try:
        display = _display_of(rfd)
        from tisph.render.live import display_problem   # a GGUI window in a child process (Vulkan + X)
        old = os.environ.get("DISPLAY")
        os.environ["DISPLAY"] = display
        try:
            problem = display_problem()
        finally:
            if old is None:
                os.environ.pop("DISPLAY", None)
            else:
                os.environ["DISPLAY"] = old
        if problem is not None:
            if REQUIRE:
                pytest.fail(f"TISPH_REQUIRE_VULKAN=1 but {problem}")
            pytest.skip(problem)
        yield display
    finally:
        os.close(rfd)
        proc.terminate()
        proc.wait(timeout=30)


_IGNORE_X_ERRORS = None


def _top_level_names(display):
    """Names of the top-level windows on `display` (libX11 through ctypes), or None without libX11."""
    path = ctypes.util.find_library("X11")
    if path is None:
        return None
    x = ctypes.CDLL(path)
    x.XOpenDisplay.restype, x.XOpenDisplay.argtypes = ctypes.c_void_p, [ctypes.c_char_p]
    x.XDefaultRootWindow.restype, x.XDefaultRootWindow.argtypes = ctypes.c_ulong, [ctypes.c_void_p]
    x.XQueryTree.argtypes = [ctypes.c_void_p, ctypes.c_ulong, ctypes.POINTER(ctypes.c_ulong),
                             ctypes.POINTER(ctypes.c_ulong), ctypes.POINTER(ctypes.POINTER(ctypes.c_ulong)),
                             ctypes.POINTER(ctypes.c_uint)]
    x.XFetchName.argtypes = [ctypes.c_void_p, ctypes.c_ulong, ctypes.POINTER(ctypes.c_char_p)]
    x.XCloseDisplay.argtypes = [ctypes.c_void_p]
    # a window can close between XQueryTree and XFetchName (BadWindow); Xlib's default handler would end this
    # process, so errors are ignored here (the handler is kept referenced for as long as it is installed)
    global _IGNORE_X_ERRORS
    if _IGNORE_X_ERRORS is None:
        _IGNORE_X_ERRORS = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)(lambda d, e: 0)
        x.XSetErrorHandler.restype, x.XSetErrorHandler.argtypes = ctypes.c_void_p, [ctypes.c_void_p]
        x.XSetErrorHandler(ctypes.cast(_IGNORE_X_ERRORS, ctypes.c_void_p))
    dpy = x.XOpenDisplay(display.encode())
    if not dpy:
        return []
    try:
        root, parent = ctypes.c_ulong(), ctypes.c_ulong()
        children, n = ctypes.POINTER(ctypes.c_ulong)(), ctypes.c_uint()
        x.XQueryTree(dpy, x.XDefaultRootWindow(dpy), ctypes.byref(root), ctypes.byref(parent),
                     ctypes.byref(children), ctypes.byref(n))
        names = []
        for k in range(n.value):
            name = ctypes.c_char_p()
            if x.XFetchName(dpy, children[k], ctypes.byref(name)) and name.value:
                names.append(name.value.decode(errors="replace"))
        return names
    finally:
        x.XCloseDisplay(dpy)


def _run(*extra, env, cwd, run=RUN):
    return subprocess.Popen([sys.executable, "-m", "tisph", *run, *extra], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=cwd, env=env)


def test_live_window_under_xvfb(xvfb, tmp_path):
    # Given an X display (Xvfb) and a small implosion run with --live
    env = dict(os.environ, DISPLAY=xvfb)
    proc = _run("--live", "--out", "out", env=env, cwd=tmp_path, run=RUN_LIVE)
    # When it runs, the X server is asked which top-level windows exist
    seen = set()
    while proc.poll() is None:
        seen.update(_top_level_names(xvfb) or [])
        time.sleep(0.05)
    out, err = proc.communicate()
    # Then the run completes and its outputs exist (the message keeps stdout too: one parallel cold-cache run
    # here, 2026-12-22, saw exit status 1 with nothing after the run's first line on stderr; not reproduced)
    assert proc.returncode == 0, f"exit {proc.returncode}\nstderr:\n{err}\nstdout:\n{out}"
    assert (tmp_path / "out" / "riemann" / "snapshot_0000.npz").is_file()
    # and a window named "tisph" was open on the display (where libX11 can be loaded to ask)
    if _top_level_names(xvfb) is not None:
        assert "tisph" in seen, (seen, err)
    # and the summary line says it was updated during the run, drawing a small share of the run time (the
    # rule aims at 4 %; a few updates on a shared machine measure it loosely, hence 25 %)
    line = [ln for ln in err.splitlines() if ln.startswith("tisph: --live: window")]
    assert len(line) == 1, err
    print(line[0])
    words = line[0].replace("update ", "updates ").split()
    updates = int(words[words.index("updates") - 1])
    share = float(words[words.index("%") - 1])
    assert updates >= 1 and share < 25.0, line[0]
    # and no imgui.ini was left in the working directory
    assert not (tmp_path / "imgui.ini").exists()


@pytest.mark.parametrize("display", [None, ":7391"], ids=["unset", "no-server"])
def test_live_without_a_display_runs_headless(tmp_path, display):
    # Given no display: DISPLAY unset, or set to a display where no X server listens
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    if display:
        env["DISPLAY"] = display
    # When a run asks for --live
    proc = _run("--live", "--quiet", "--out", "out", env=env, cwd=tmp_path)
    out, err = proc.communicate(timeout=600)
    # Then it completes headless, with one clear line about the window and nothing else on stderr
    assert proc.returncode == 0, err
    assert (tmp_path / "out" / "riemann" / "snapshot_0000.npz").is_file()
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("[Taichi]")]
    assert len(lines) == 1, err
    assert lines[0].startswith("tisph: --live: ") and lines[0].endswith("the run goes on headless")
    assert ("DISPLAY is not set" if display is None else f"DISPLAY={display}") in lines[0]


def test_a_held_connection_keeps_a_bare_xvfb_from_resetting():
    # Given a private Xvfb started as xvfb-run starts it (it resets when its last client disconnects, wiping
    # the atoms clients made), with tisph's DisplayHold open on it (what `--live` holds while it opens its window),
    from tisph.render.live import DisplayHold
    proc, rfd = _start_xvfb()
    try:
        display = _display_of(rfd)
        hold = DisplayHold(display)
        if not hold.held:
            pytest.skip("libX11 cannot be loaded to hold a connection")
        x = ctypes.CDLL(ctypes.util.find_library("X11"))
        x.XOpenDisplay.restype, x.XOpenDisplay.argtypes = ctypes.c_void_p, [ctypes.c_char_p]
        x.XInternAtom.restype, x.XInternAtom.argtypes = ctypes.c_ulong, [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int]
        x.XCloseDisplay.argtypes = [ctypes.c_void_p]
        # When one client makes an atom and disconnects (the probe child's pattern), and another connects,
        a = x.XOpenDisplay(display.encode())
        assert a and x.XInternAtom(a, b"TISPH_RESET_PROBE", 0) != 0
        x.XCloseDisplay(a)
        time.sleep(0.5)   # time for a reset to happen, if the server were left without a client
        b = x.XOpenDisplay(display.encode())
        # Then the second client connects and the atom still exists: the server did not reset (without the
        # hold it does: the connection is refused during the reset, or the atom is gone after it)
        assert b, "the X server refused a connection"
        try:
            assert x.XInternAtom(b, b"TISPH_RESET_PROBE", 1) != 0
        finally:
            x.XCloseDisplay(b)
            hold.release()
    finally:
        os.close(rfd)
        proc.terminate()
        proc.wait(timeout=30)
