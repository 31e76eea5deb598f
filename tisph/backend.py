"""The one place where tisph starts the Taichi runtime (docs/design.md rule 3).

`init(arch, fp)` calls `ti.init` with `enable_fallback=False`, so that a missing CUDA or Vulkan device is an
error and never a silent run on the CPU, and reports the arch that actually ran.

Taichi prints its banner ("[Taichi] version ...") when it is imported and "[Taichi] Starting on arch=..." in
`ti.init`, both on stdout (its C++ log goes to stderr). `import_taichi()` (called by the CLI before anything
imports taichi) and `init` send them to stderr, so that stdout carries only tisph's own results; with
quiet=True they are not shown.
"""
import contextlib
import os
import sys

ARCHS = ("cpu", "vulkan", "cuda")
CACHE_BYTES = 512 << 20  # Taichi's offline cache limit, 512 MiB (see init; the suite writes ~250 MB)
PRECISIONS = {"f32": 32, "f64": 64, "32": 32, "64": 64}

_current = None  # dict(arch=..., fp=...) of the running runtime, or None


@contextlib.contextmanager
def _stdout_to_stderr(quiet=False):
    """Inside: file descriptor 1 points at stderr (quiet: at /dev/null), so what Taichi prints there (Python
    prints, flushed before leaving, and C++ writes) does not reach stdout. sys.stdout itself is left alone:
    replaced during the import of taichi, Taichi would take it for a notebook's wrapped stdout and add a
    print-buffer pop to every kernel call. Restored on exit, whatever happens inside."""
    with contextlib.suppress(Exception):
        sys.stdout.flush()
    target = os.open(os.devnull, os.O_WRONLY) if quiet else 2
    try:
        saved = os.dup(1)
        os.dup2(target, 1)
    except OSError:  # no fd 1 (an embedded interpreter): nothing to redirect
        saved = None
    try:
        yield
    finally:
        with contextlib.suppress(Exception):
            sys.stdout.flush()
        if saved is not None:
            os.dup2(saved, 1)
            os.close(saved)
        if quiet:
            os.close(target)


def import_taichi(quiet=False):
    """Import taichi with its banner ("[Taichi] version ...") on stderr, or nowhere when quiet; returns the
    module. The CLI calls it first, before any tisph module that imports taichi at its top."""
    if "taichi" in sys.modules:
        return sys.modules["taichi"]
    with _stdout_to_stderr(quiet):
        import taichi
    return taichi


def _memoise_source_positions(ti):
    """Taichi 1.7.4 builds the source snippet of every AST node of every kernel it transforms (the "File ...,
    line ..." text with the code and a ^^^ hint, kept for its compile and runtime errors) eagerly, with
    textwrap, each time a kernel is transformed: in every process and for every Simulation, since its kernels
    are closures over its own fields (~0.2 s of a 0.9 s Simulation at the implosion's n = 81). The snippet is
    a pure function of the node's position and the source lines it spans, so a memo keyed by exactly those
    returns the same text: Taichi's errors are unchanged. Installed once; only on the Taichi it was written
    for (docs/performance.md §2c)."""
    from taichi.lang.ast import ast_transformer_utils as utils
    ctx_cls = getattr(utils, "ASTTransformerContext", None)
    plain = getattr(ctx_cls, "get_pos_info", None)
    if tuple(ti.__version__) != (1, 7, 4) or plain is None or getattr(plain, "_tisph_memo", False):
        return
    memo = {}

    def get_pos_info(self, node):
        try:
            key = (self.file, self.lineno_offset, self.indent, self.func.func.__name__, type(node).__name__,
                   node.lineno, node.end_lineno, node.col_offset, node.end_col_offset,
                   node.body[0].lineno if isinstance(getattr(node, "body", None), list) and node.body else 0,
                   tuple(self.src[node.lineno - 1:node.end_lineno]))
        except (AttributeError, TypeError, IndexError):   # not a node of the usual shape: no memo
            return plain(self, node)
        text = memo.get(key)
        if text is None:
            text = memo[key] = plain(self, node)
        return text
    get_pos_info._tisph_memo, get_pos_info._tisph_plain = True, plain
    ctx_cls.get_pos_info = get_pos_info


def check_threads(threads):
    """None (all cores) or a whole number >= 1; anything else is a ConfigError."""
    from .errors import ConfigError
    if threads is None:
        return None
    if isinstance(threads, bool) or not float(threads).is_integer() or int(threads) < 1:
        raise ConfigError(f"threads must be a whole number >= 1, not {threads}")
    return int(threads)


def parse_fp(fp):
    """'f32'/'32'/32 -> 32, 'f64'/'64'/64 -> 64; anything else is a ConfigError."""
    from .errors import ConfigError
    key = str(fp).lower()
    if key not in PRECISIONS:
        raise ConfigError(f"unknown precision {fp!r}; choose one of f32, f64")
    return PRECISIONS[key]


def init(arch="cpu", fp="f64", *, threads=None, debug=False, fast_math=None, quiet=False, kernel_profiler=False):
    """Start (or restart) Taichi on `arch` ('cpu' | 'vulkan' | 'cuda') with default float `fp`.

    fast_math defaults to True except for f64 on CUDA (where it lowers sqrt precision; docs/design.md §2.4). On the
    CPU it lets LLVM vectorise the pair-loop reductions (2-3x faster passes); it reassociates sums and fuses
    multiply-adds, so results change at round-off level only, and tisph's NaN checks use bit patterns that
    fast-math cannot fold away. Returns a dict
    with the arch that ran and the precision, for meta.json. Raises BackendError if the arch is absent.
    Taichi's own prints go to stderr (quiet: nowhere). kernel_profiler: Taichi's per-kernel timer (benchmarks
    only: `benchmarks/step_cost.py --profile`).
    """
    from .errors import BackendError, ConfigError
    global _current
    if arch not in ARCHS:
        raise ConfigError(f"unknown backend {arch!r}; choose one of {', '.join(ARCHS)}")
    bits = parse_fp(fp)
    threads = check_threads(threads)
    if arch == "vulkan":
        os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")  # silences lavapipe's runtime-dir warning
    ti = import_taichi(quiet)
    _memoise_source_positions(ti)
    ti_arch = {"cpu": ti.cpu, "vulkan": ti.vulkan, "cuda": ti.cuda}[arch]
    kw = dict(arch=ti_arch, default_fp=ti.f64 if bits == 64 else ti.f32, default_ip=ti.i32,
              enable_fallback=False, log_level=ti.ERROR, debug=debug, kernel_profiler=bool(kernel_profiler),
              fast_math=not (arch == "cuda" and bits == 64) if fast_math is None else fast_math)
    if arch == "cpu" and threads:
        kw["cpu_max_num_threads"] = threads
    # Taichi's offline cache keeps at most 100 MB of compiled kernels and then drops the least recently used
    # quarter; the test suite alone writes ~250 MB, so the main job's kernels were dropped and compiled again
    # after it (5.6-7.5 s of setup a method instead of 1.9-2.8 s; docs/performance.md §2h).
    kw["offline_cache_max_size_of_files"] = CACHE_BYTES
    try:
        with _stdout_to_stderr(quiet):
            if _current is not None:
                ti.reset()
            ti.init(**kw)
    except Exception as exc:  # Taichi raises RuntimeError for an absent device
        _current = None
        raise BackendError(f"backend {arch!r} is not available here ({str(exc).strip().splitlines()[-1]})") from None
    ran = ti.lang.impl.current_cfg().arch
    ran_name = {ti.x64: "cpu", ti.arm64: "cpu", ti.vulkan: "vulkan", ti.cuda: "cuda"}.get(ran, str(ran))
    if ran_name != arch:
        raise BackendError(f"asked for {arch!r} but Taichi started {ran_name!r}")
    if bits == 64 and ran_name != "cpu":
        _require_f64(ti, ran_name)
    _current = dict(arch=ran_name, fp=f"f{bits}", fast_math=kw["fast_math"], taichi=".".join(map(str, ti.__version__)))
    return dict(_current)


def _require_f64(ti, arch):
    """f64 on a GPU needs device support (Vulkan: shaderFloat64): compile and run one f64 kernel, so that a
    device without it is a clear error here and not a failure deep inside the first pass."""
    from .errors import BackendError
    probe = ti.field(ti.f64, shape=2)

    @ti.kernel
    def twice():
        for i in range(2):
            probe[i] = ti.sqrt(2.0 + ti.cast(i, ti.f64)) * 1.0000000000000002

    try:
        twice()
        ok = abs(float(probe[0]) - 2.0 ** 0.5) < 1e-15
    except Exception as exc:  # compilation or launch failure on the device
        raise BackendError(f"backend {arch!r} has no usable f64 on this device ({exc}); use --fp f32") from None
    if not ok:
        raise BackendError(f"backend {arch!r} computed f64 with f32 precision here; use --fp f32")


def is_f64():
    """True if the running Taichi runtime's default float is f64 (the one place that asks; valid after init)."""
    import taichi as ti
    return ti.lang.impl.get_runtime().default_fp == ti.f64


def np_float():
    """The NumPy dtype matching Taichi's default float (float64 or float32)."""
    import numpy as np
    return np.float64 if is_f64() else np.float32


def float_bits_int():
    """The Taichi integer type as wide as the default float (for bit-pattern tricks: finiteness, max)."""
    import taichi as ti
    return ti.i64 if is_f64() else ti.i32


FIELD_TREES = 512  # Taichi 1.7.4's LLVM backends hold at most 512 field (SNode) trees a process, then crash
FIELD_TREES_PER_SIMULATION = 8  # a Simulation makes about 5 (tisph.studies.bench: 6, 11, 16 after 1, 2, 3)


def check_field_room():
    """Raise BackendError before a Simulation would pass Taichi's limit of field trees in this process (past it
    Taichi 1.7.4 crashes with a segmentation fault, not an error: the bench's cpu f64 worker at its 99th point).
    Fields are never freed while the runtime lives, so a long study runs its points in several processes."""
    from taichi.lang import impl
    from .errors import BackendError
    prog = impl.get_runtime().prog
    used = prog.get_snode_tree_size() if prog is not None and hasattr(prog, "get_snode_tree_size") else 0
    if used + FIELD_TREES_PER_SIMULATION > FIELD_TREES:
        raise BackendError(f"this process has made {used} of Taichi's {FIELD_TREES} field trees: no room for "
                           "another Simulation; run further simulations in a new process")


def current():
    """The running backend as a dict (arch, fp), or None if `init` has not been called."""
    return None if _current is None else dict(_current)
