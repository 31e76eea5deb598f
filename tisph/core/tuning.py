"""The pair loops' CPU code choices that depend on the vector unit, each measured on a machine of both kinds.

Two compile-time choices of the pair loops give the same results bit for bit (exact sums; tests/
test_neighbours.py, tests/test_second_order.py) but cost differently from one CPU to another:
- `lane_pad`: round each candidate row up to a multiple of the vector width, the extra lanes placed far away;
- `skip_beyond_support`: a costly pair hook (riemann-muscl's reconstruction) tests the support first, instead
  of a branch-free loop that evaluates every candidate and lets the kernel's zero mask it.
Both were tuned on an Intel Xeon with AVX-512 (2026-12-15/21), where padding and the skip were faster; on an
AMD EPYC with AVX2 only (2026-12-22) both are slower (benchmarks/NOTES.md, eleventh session): f32 implosion
n = 201, classic, force pass 97 -> 51 ms and density 16 -> 10 ms without padding; f64 adaptive h, n = 101,
force 46 -> 30 ms; riemann-muscl n = 201 with exact sums, 2.6x -> 1.9x riemann's step branch-free (with the
ball of cells, core/neighbours.py). So the CPU's vector unit picks them: AVX-512 takes the Xeon's choices,
any other CPU the EPYC's. `WIDE` overrides the detection (tests run both paths on any machine).
"""
import functools

WIDE = None  # True / False: take the AVX-512 / the other choices whatever the CPU (tests); None: detect


@functools.lru_cache(maxsize=1)
def _has_avx512():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("flags"):
                    return "avx512f" in line.split()
    except OSError:  # not Linux: no flags to read
        pass
    return False


def wide_vectors():
    """True where the AVX-512 tuning applies (this CPU has AVX-512F, or WIDE says so)."""
    return _has_avx512() if WIDE is None else bool(WIDE)


def lane_pad(grid, light):
    """The multiple that for_each_candidate rounds each row's candidate range up to (1: none), for the pair loops
    over `grid`. On the CPU the vectorised pair loop takes a vector of candidates an iteration (f32: 16 in the
    light loops, 8 lanes interleaved twice, and 8 in the force loop; f64: 8 and 4) and runs a row's remainder
    one by one, so short rows are much remainder, and padding lanes placed far away were cheaper on the AVX-512
    Xeon (f32: implosion n = 315, density 29.1 -> 16.1 ms, force 35.3 -> 29.9 ms; f64 with variable reach,
    whose small cells give rows of a few candidates: a step 18.5-18.9 -> 15.8-16.4 ms at n = 101). f64 with one
    reach (rows of ~18 against 4 lanes) got slower padded there (12.5-13.6 -> 14.4-15.2 ms), so it is not
    (benchmarks/NOTES.md, eighth session). On an AVX2 CPU padding is slower everywhere (module docstring).
    Never on a GPU, where each thread runs its candidates serially."""
    from ..backend import current, is_f64
    cur = current()
    if cur is None or cur["arch"] != "cpu" or not wide_vectors() or (is_f64() and not grid.variable_reach):
        return 1
    lanes = 4 if is_f64() else 8  # the 256-bit vectors LLVM prefers there
    return 2 * lanes if light else lanes


def skip_beyond_support(method):
    """Whether the force and gradient passes test the support before `method`'s pair hook: the method's
    `heavy_pair` if it is True or False, and for None (a costly hook) where that was measured faster or not
    measured otherwise: a CPU with AVX-512 (module docstring), a GPU (each thread skips the loads of the
    candidates it does not keep, as before this module)."""
    from ..backend import current
    heavy = method.heavy_pair
    if heavy is not None:
        return bool(heavy)
    cur = current()
    return cur is None or cur["arch"] != "cpu" or wide_vectors()
