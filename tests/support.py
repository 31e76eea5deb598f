"""Helpers shared by the test modules (imported as `from support import ...`: pytest puts tests/ on sys.path;
fixtures live in conftest.py, which no test imports)."""
import numpy as np

from tisph.lattice import cell_centred


def random_box_state(dim, n_side, *, seed=0, jitter=0.3, v_scale=0.5, walls=False, h_spread=0.0,
                     kernel="gaussian", method="riemann"):
    """A jittered cell-centred lattice in [0,1]^dim with random velocities, densities and pressures (for rate
    tests). Returns (cfg, InitialState)."""
    from tisph.config import SimConfig
    from tisph.scene import InitialState
    rng = np.random.default_rng(seed)
    x, spacing = cell_centred((0.0,) * dim, (1.0,) * dim, n_side)
    dx = spacing[0]
    x = np.clip(x + rng.uniform(-jitter, jitter, x.shape) * dx, 1e-9, 1 - 1e-9)
    n = len(x)
    rho = rng.uniform(0.8, 1.5, n)
    m = rho * dx ** dim
    h = 1.3 * dx * (1.0 + h_spread * rng.uniform(-1, 1, n))
    cfg = SimConfig(dim=dim, box_lo=(0.0,) * dim, box_hi=(1.0,) * dim, walls=(walls,) * dim,
                    kernel=kernel, method=method, n=n_side)
    state = InitialState(x=x, v=rng.uniform(-v_scale, v_scale, (n, dim)), m=m, rho=rho,
                         p=rng.uniform(0.5, 2.0, n), h=h)
    return cfg, state


def differing_fields(fp, module, call, pairs, keys=("x", "v", "u", "rho", "h", "a", "du")):
    """Run `module.call` (a function of tests/ returning {name: state}) in a fresh interpreter on the CPU in `fp`
    with IEEE arithmetic (fast-math off: the exact sums' setting), then compare out[a][k] with out[b][k] bit for
    bit for each (a, b) in `pairs` and each field k. Returns (returncode, stderr, the differing (a, b, k) list)."""
    import json
    import subprocess
    import sys
    from pathlib import Path
    script = (f"import json, numpy as np; from tisph import backend; backend.init('cpu', '{fp}', fast_math=False, "
              f"quiet=True); from {module} import *; out = {call}; "
              f"print(json.dumps([(a, b, k) for a, b in {pairs!r} for k in {tuple(keys)!r} "
              "if not np.array_equal(out[a][k], out[b][k])]))")
    proc = subprocess.run([sys.executable, "-c", script], cwd=Path(__file__).parent, capture_output=True, text=True,
                          timeout=600)
    lines = proc.stdout.strip().splitlines()
    return proc.returncode, proc.stderr, (json.loads(lines[-1]) if proc.returncode == 0 and lines else None)


def interrupt_after(cmd, marker, send, *, attempts=2, **popen):
    """Start `cmd`, wait until the file `marker` exists, then `send(proc)` (a SIGINT). Returns (proc, stderr,
    alive): `alive` says the process was still running when the signal went out. A run that had already ended
    by then did not test the interrupt (on a loaded machine the poll can miss the window), so it is tried
    again, up to `attempts` times; a signal that a running process ignores is a failure of the caller's
    assertions, never retried."""
    import signal
    import subprocess
    import time
    # the child starts with SIGINT at its default, as from a terminal: a process inherits an ignored SIGINT
    # (and Python then never installs its KeyboardInterrupt handler), and this test process may have had it
    # ignored by an in-process run before (seen: exit 0 after the signal, in fresh clones)
    popen.setdefault("preexec_fn", lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    for _ in range(attempts):
        if marker.parent.exists():
            for old in marker.parent.parent.rglob("*"):
                if old.is_file():
                    old.unlink()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen)
        deadline = time.monotonic() + 240
        while not marker.exists() and proc.poll() is None:
            assert time.monotonic() < deadline, f"no {marker.name} within 240 s"
            time.sleep(0.02)
        alive = proc.poll() is None
        if alive:
            send(proc)
        _, err = proc.communicate(timeout=120)
        if alive:
            return proc, err, alive
    return proc, err, alive
