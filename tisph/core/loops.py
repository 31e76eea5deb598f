"""Light loops run serially on the CPU at small N (docs/performance.md §2b).

A parallel range-for on ti.cpu costs 80-120 us to start, whatever its length (Taichi wakes its worker threads
through futexes; measured on this machine kind, 1 or 2 threads alike), while a light loop - a kick, a gather, a
cell count, a ghost copy: a few ns per element - over 1000 particles does ~5 us of work. A step has ~20 such
loops, so at the main job's N = 6561 they cost ~2 ms of a 10 ms step and in 1D (N = 1000) most of it.
Below SERIAL_BELOW elements these loops are serialized (a compile-time choice per object: `serial`).
The pair passes are serialized only where their whole work is of the order of that start cost: fewer than
SERIAL_PAIRS_BELOW pair evaluations a pass (`pair_serial`; Sod, 1000 particles x ~10 neighbours: density
0.11 ms and force 0.15 ms serial against 0.33 and 0.32 ms parallel on two threads, 1.51 -> 1.00 ms a step).
On a GPU a serial loop would run on one thread, so there they never are.
Serial loops are deterministic, like the parallel ones (no float atomics in either).
"""
SERIAL_BELOW = 20000
SERIAL_PAIRS_BELOW = 20000
NEIGHBOURS = {1: 10, 2: 50, 3: 250}  # about the neighbours a particle has at tisph's h factors, per dimension


def light_serial(n):
    """True if the light loops over `n` elements should run serially on the running backend."""
    from ..backend import current
    rt = current()
    return bool(rt is not None and rt["arch"] == "cpu" and n < SERIAL_BELOW)


def pair_serial(n, dim):
    """True if the pair passes over `n` particles in `dim` dimensions should run serially on the running
    backend: about n x NEIGHBOURS[dim] pair evaluations a pass, below SERIAL_PAIRS_BELOW (1D: n < 2000,
    2D: n < 400, 3D: n < 80)."""
    return light_serial(n) and n * NEIGHBOURS[dim] < SERIAL_PAIRS_BELOW
