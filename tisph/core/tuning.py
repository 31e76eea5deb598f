"""The pair loops' CPU code choices that depend on the vector unit, each measured on a machine of both kinds.

Two compile-time choices of the pair loops give the same results bit for bit (exact sums; tests/
test_neighbours.py, tests/test_second_order.py) but cost differently from one CPU to another:
- `lane_pad` (with `min_padded_remainder`): round a candidate row up to a multiple of the loop's vector block,
  the extra lanes placed far away, so that LLVM's vector loop takes the whole row instead of leaving a
  remainder to its scalar loop;
- `skip_beyond_support`: a costly pair hook (riemann-muscl's reconstruction) tests the support first, instead
  of a branch-free loop that evaluates every candidate and lets the kernel's zero mask it.
Both were tuned on an Intel Xeon with AVX-512 (2026-12-15/21), where padding and the skip were faster. On an
AMD EPYC with AVX2 only, the skip is slower (riemann-muscl n = 201 with exact sums, 2.6x -> 1.9x riemann's step
branch-free, 2026-12-22), and padding to the Xeon's widths was slower too (f32 implosion n = 201, classic, force
pass 97 -> 51 ms without it), but padding to the block LLVM actually uses there (16 candidates: 4 lanes, 4
interleaved, read from the optimized IR) is faster in every scene measured (2026-12-23: implosion riemann f64
exact sums a step -20 %, adaptive h -27 %, Sedov 2D -30 %, 3D -22 %, 1D shock tube -30 %; benchmarks/NOTES.md,
twelfth session). So the CPU's vector unit picks them: AVX-512 takes the Xeon's choices, any other CPU the
EPYC's. An AMD EPYC with AVX-512 (Zen 5, 2026-12-24) takes the Xeon's padding, measured faster there too (f32,
float sums, n = 315, a step: classic 23.5 -> 20.7 ms, riemann 29.4 -> 25.8, riemann-muscl 54.1 -> 44.7; Noh 100^2
riemann 10.6 -> 7.8), but not the skip, which was 1.6-2.7x slower there: the skip follows the vendor as well
(skip_beyond_support). `WIDE` overrides the detection of both (tests run both paths on any machine).
"""
import functools

COMPACT = None  # True / False: collect the pairs first (for_each_pair) or not, whatever the backend (tests); None: tuned
WIDE = None  # True / False: take the AVX-512 / the other choices whatever the CPU (tests); None: detect
PADS = None  # {loop: multiple} overrides lane_pad for those loops (experiments, tests); None: the tuned choice
MIN_REMAINDER = None  # overrides min_padded_remainder (experiments, tests); None: the tuned choice


@functools.lru_cache(maxsize=1)
def _cpuinfo():
    """(vendor_id, flags) of the first CPU in /proc/cpuinfo; ("", set()) where there is none (not Linux)."""
    vendor, flags = "", set()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("vendor_id") and not vendor:
                    vendor = line.split(":", 1)[1].strip()
                elif line.startswith("flags"):
                    flags = set(line.split(":", 1)[1].split())
                    break
    except OSError:
        pass
    return vendor, flags


def _has_avx512():
    return "avx512f" in _cpuinfo()[1]


def _is_amd():
    return _cpuinfo()[0] == "AuthenticAMD"


def wide_vectors():
    """True where the AVX-512 tuning applies (this CPU has AVX-512F, or WIDE says so)."""
    return _has_avx512() if WIDE is None else bool(WIDE)


def lane_pad(grid, loop, exact_sums=False):
    """The multiple that for_each_candidate rounds each row's candidate range up to (1: none), for the pair loop
    `loop` ("density", "gradient" or "force") over `grid`. LLVM vectorises a pair loop with a vector of VF
    candidates, interleaved UF times, and runs a row's remainder (len mod VF x UF) one candidate at a time, so a
    row shorter than VF x UF is all scalar. Padding lanes placed far away (candidate_x) contribute exactly 0 and
    remove that remainder: worth it where the scalar remainder costs more than the extra vector lanes.
    - AVX-512 (the Xeon, 2026-12-15/21): f32 16 (density, gradient) / 8 (force); f64 with variable reach 8 / 4
      (a step 18.5-18.9 -> 15.8-16.4 ms at n = 101); f64 with one reach none (padded was 12.5-13.6 -> 14.4-15.2 ms).
    - Other CPUs (an AMD EPYC with AVX2, 2026-12-23): the optimized IR shows the force and gradient loops
      vectorised 4 vectors of 256 bits at a time: VF x UF = 16 candidates with f64 or `exact_sums` (int64
      sums, also in f32), 32 in f32 with float sums (8 for riemann-muscl's f64 force loop), and 4 or 8 for the
      density loop, whose vector body has a vector remainder. Rows hold ~18 candidates at the implosion's
      reach 2, so most rows are largely scalar: padded, riemann's f64 force pass at n = 101 went 23.8 -> 18.0
      ms (exact sums), a f32 step (float sums) 16.6 -> 7.1 ms (classic 10.2 -> 5.8; benchmarks/NOTES.md,
      twelfth session). 16 covers VF x UF = 8 too; the density loop gains nothing padded (6.2 -> 6.7 ms at 4,
      f32 10.2 -> 11.1 at 8), so it is not. The earlier trial here (2026-12-22: 4 lanes for the force loop, 8
      for the light ones) missed these blocks and was slower.
    `PADS` overrides (experiments, tests). Never on a GPU, where each thread runs its candidates serially."""
    from ..backend import current, is_f64
    if PADS is not None and loop in PADS:
        return int(PADS[loop])
    cur = current()
    if cur is None or cur["arch"] != "cpu":
        return 1
    if not wide_vectors():  # 4 vectors of 256 bits: 16 lanes of 64 bits (f64, or exact sums' int64), else 32
        return 1 if loop == "density" else (16 if is_f64() or exact_sums else 32)
    if is_f64() and not grid.variable_reach:
        return 1
    lanes = 4 if is_f64() else 8  # the 256-bit vectors LLVM prefers there
    return lanes if loop == "force" else 2 * lanes


def collected_pad(grid, loop, exact_sums=False):
    """The multiple that CellGrid.for_each_pair rounds each run of its hook over the collected pairs up to (1:
    none): lane_pad's, at constant h. LLVM runs the hook loop in vector blocks of VF x UF pairs (16 for the f64
    force and gradient loops on AVX2) and the rest one pair at a time; padded with lanes that add exact zeros,
    riemann's force pass at n = 315 went 34.1 -> 29.4 ms, classic's 22.4 -> 19.4 (float sums, 2 threads;
    docs/performance.md §2k). With adaptive h (variable reach) it was slower (Noh 100^2, t = 0.3, one thread, a
    step: riemann 21.1 ms unpadded, 21.0 / 23.8 / 24.6 padded to 4 / 8 / 16; riemann-muscl 33.4 against 35.5-37.2),
    so none there. The density loop is not padded (lane_pad: its loop has a vector remainder)."""
    return 1 if grid.variable_reach else lane_pad(grid, loop, exact_sums)


def min_padded_remainder(pad):
    """The shortest remainder (row length mod `pad`) that for_each_candidate pads up to `pad`; shorter ones run
    one candidate at a time. AVX-512: 1 (every row padded, as measured there). Other CPUs: pad / 4 (4 of 16):
    a few scalar candidates cost less than a block of 16 lanes, and rows of a few candidates (3D, the fine cells
    of adaptive h around a Sedov blast) stay unpadded (benchmarks/NOTES.md, twelfth session)."""
    if MIN_REMAINDER is not None:
        return int(MIN_REMAINDER)
    return 1 if wide_vectors() else max(1, pad // 4)


def skip_beyond_support(method):
    """Whether the force and gradient passes test the support before `method`'s pair hook: the method's
    `heavy_pair` if it is True or False, and for None (a costly hook) where that was measured faster or not
    measured otherwise: an Intel CPU with AVX-512 (module docstring), a GPU (each thread skips the loads of the
    candidates it does not keep, as before this module). Not on AMD CPUs, with or without AVX-512: on an AMD
    EPYC with AVX-512 (Zen 5, family 26; 2026-12-24) the skip made riemann-muscl's step at n = 315 2.1x slower
    with exact sums (100 -> 207 ms), 1.75x with float sums (82 -> 143 ms), 2.7x in f32 (45 -> 123 ms), and its
    Noh 100^2 step 1.6x slower (14.0 -> 22.3 ms; benchmarks/NOTES.md, twenty-first session)."""
    from ..backend import current
    heavy = method.heavy_pair
    if heavy is not None:
        return bool(heavy)
    cur = current()
    if cur is None or cur["arch"] != "cpu":
        return True
    if WIDE is not None:
        return bool(WIDE)
    return _has_avx512() and not _is_amd()


COMPACT_MIN_PARTICLES = 4000  # below it compact_pairs is False: the collected loops compile ~2-3 s longer


def compact_pairs(n):
    """Whether the pair passes of a run of n particles collect the pairs inside the support first and run their
    hooks over them (CellGrid.for_each_pair) instead of the branch-free candidate rows (for_each_candidate).
    On the CPU the hook then runs on about half the candidates, in one long loop instead of rows of ~18
    (2026-12-24, AMD EPYC with AVX2, implosion n = 201, kernel minima: force pass riemann 36 -> 22 ms,
    riemann-muscl 56 -> 35 ms, its gradient pass 26 -> 19 ms, adaptive h's force 49 -> 28-32 ms and density
    18-24 -> 16-20 ms; the same bits with exact sums; benchmarks/NOTES.md, seventeenth session). The walk that
    stops and resumes around its buffer compiles 2-3 s longer per Simulation (riemann-muscl 8 -> 10-12 s cold),
    more than a run of a few thousand particles saves, so only from COMPACT_MIN_PARTICLES on. Not measured on
    an AVX-512 CPU; taken there too. Not on a GPU, where each thread walks its candidates alone and the local
    buffer would live in slow memory: untested there, so the GPU keeps the measured path. `COMPACT` overrides
    (tests run both). f32 too since the walk got cheaper (its rows' cells computed once, docs/performance.md §2j):
    there the rows' vector loop takes 32 candidates a block with float sums, and before that the collected force
    pass alone was 2-2.5x slower (N = 1e5, no walls, classic 193 -> 78, riemann 136 -> 85 M pairs/s), but with
    the cheaper walk and the step's pair list a whole step is faster collected (implosion n = 315, f32, 2 threads:
    classic 45.5-45.9 -> 39.1-40.5 ms, riemann 64.6-66.5 -> 50.0-50.3; n = 81: riemann-muscl 8.9-9.7 -> 7.3)."""
    from ..backend import current
    if COMPACT is not None:
        return bool(COMPACT)
    cur = current()
    return cur is not None and cur["arch"] == "cpu" and n >= COMPACT_MIN_PARTICLES
