"""One study run in a fresh interpreter (one backend.init per process, so runs cannot disturb each other).

The parent calls `launch(module, tag, task, timeout)`: it runs `python -m <module> --worker <task JSON>`,
whose worker prints its result row as one line `tag + JSON` on stdout (`emit`). A worker that dies, prints no
row or runs out of time gives an 'error' row with the reason, so a sweep never loses its other runs.
"""
import json
import subprocess
import sys


def emit(tag, row):
    """The worker's result line."""
    print(tag + json.dumps(row, default=float), flush=True)


def launch(module, tag, task, timeout):
    cmd = [sys.executable, "-m", module, "--worker", json.dumps(task)]
    base = dict(method=task["method"], n=task["n"], status="error")
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return dict(base, failure=f"timed out after {timeout:g} s")
    for line in reversed(proc.stdout.splitlines()):
        if line.startswith(tag):
            return json.loads(line[len(tag):])
    tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
    return dict(base, failure=f"worker exited {proc.returncode}: {tail}")
