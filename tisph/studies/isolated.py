"""One study run in a fresh interpreter (one backend.init per process, so runs cannot disturb each other).

The parent calls `launch(module, tag, task, timeout)`: it runs `python -m <module> --worker <task JSON>`,
whose worker prints its result row as one line `tag + JSON` on stdout (`emit`). A worker that dies, prints no
row or runs out of time gives an 'error' row with the reason, so a sweep never loses its other runs.
`launch_all` runs a sweep's tasks, up to `jobs` at once (independent runs side by side: on 2 cores two
threads of one run at small N are only ~1.3x one thread, docs/performance.md §2f).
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


def launch_all(module, tag, tasks, timeout, jobs=1):
    """Run every task of `tasks` (a list) as `launch` does, up to `jobs` at a time; yields (index, row) as each
    run ends (in task order for jobs = 1). A task whose "threads" is None gets max(1, cores // jobs) threads
    when jobs > 1, so that the runs side by side share the cores instead of each taking all of them."""
    jobs = max(1, int(jobs))
    if jobs == 1:
        for k, task in enumerate(tasks):
            yield k, launch(module, tag, task, timeout)
        return
    from concurrent.futures import ThreadPoolExecutor, as_completed
    from ..output.side_by_side import usable_cores
    per = max(1, usable_cores() // jobs)
    tasks = [dict(t, threads=t.get("threads") or per) for t in tasks]
    with ThreadPoolExecutor(max_workers=jobs) as pool:  # threads that wait on subprocesses
        futures = {pool.submit(launch, module, tag, task, timeout): k for k, task in enumerate(tasks)}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()
