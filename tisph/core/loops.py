"""Light loops run serially on the CPU at small N (docs/performance.md §2b).

A parallel range-for on ti.cpu costs 80-120 us to start, whatever its length (Taichi wakes its worker threads
through futexes; measured on this machine kind, 1 or 2 threads alike), while a light loop - a kick, a gather, a
cell count, a ghost copy: a few ns per element - over 1000 particles does ~5 us of work. A step has ~20 such
loops, so at the main job's N = 6561 they cost ~2 ms of a 10 ms step and in 1D (N = 1000) most of it.
Below SERIAL_BELOW elements these loops are serialized (a compile-time choice per object: `serial`); the pair
passes stay parallel at every N. On a GPU a serial loop would run on one thread, so there they never are.
Serial loops are deterministic, like the parallel ones (no float atomics in either).
"""
SERIAL_BELOW = 20000


def light_serial(n):
    """True if the light loops over `n` elements should run serially on the running backend."""
    from ..backend import current
    rt = current()
    return bool(rt is not None and rt["arch"] == "cpu" and n < SERIAL_BELOW)
