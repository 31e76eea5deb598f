"""The run configuration: one frozen dataclass with every knob, and `--set key=value` overrides.

A scene module defines `CONFIG = SimConfig(...)` with its defaults; scene-specific knobs live in `options`
(a mapping whose keys are fixed by the scene). `with_overrides` accepts only known keys (docs/design.md rule 6).
"""
import ast
import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError

SUMS = ("float", "exact")  # neighbour sums (tisph/core/sums.py): plain float, or order-independent fixed point
CONDUCTIONS = ("velocity", "pressure")  # signal speeds of the artificial conduction (tisph/physics/conduction.py)
DENSITIES = ("mass", "energy")  # the density estimate (tisph/physics/density.py): eq. (1), or energy-weighted
IMPEDANCES = ("acoustic", "two-shock")  # Z of the Riemann methods (physics/riemann_solvers.py): rho c, or shock-corrected
# when a second-order method's gradients are computed (core/gradients.py): in the force pass, for the next step
# ("lagged": no pass of their own), or in their own pass before the force pass ("pass")
GRADIENTS = ("lagged", "pass")


@dataclass(frozen=True)
class SimConfig:
    dim: int = 1                         # spatial dimension: 1, 2 or 3
    box_lo: tuple = (0.0,)               # lower corner of the walled box, one entry per axis [m]
    box_hi: tuple = (1.0,)               # upper corner [m]
    walls: tuple = (True,)               # per axis: mirror-ghost walls at both ends (physics.md §8)
    gamma: float = 1.4                   # ideal-gas ratio of specific heats (paper eq. 19)
    method: str = "riemann"              # one name from tisph.methods.METHODS
    methods: tuple = ("classic", "riemann")  # the methods the CLI runs side by side by default
    kernel: str = "gaussian"             # one name from tisph.kernels.KERNELS
    h_mode: str = "constant"             # "constant" (h from the scene) or "adaptive" (physics.md §1)
    sums: str = "float"                  # neighbour sums: "float" or "exact" (order-independent, core/sums.py)
    density: str = "mass"                # density estimate: "mass" (eq. 1) or "energy" (u-weighted, physics/density.py)
    conduction: float = 0.0              # artificial conduction alpha_u (physics/conduction.py); 0: none
    conduction_speed: str = "velocity"   # its signal speed: "velocity" (approach) or "pressure" (Price 2008)
    impedance: str = "two-shock"         # Riemann methods' Z: "acoustic" (rho c, the paper) or "two-shock" (physics.md §4a)
    gradients: str = "lagged"            # second-order methods: "lagged" (from the last force pass) or "pass" (core/gradients.py)
    eta_h: float = 1.3                   # adaptive h: h_i = eta_h (m_i / rho_i)^(1/dim)
    alpha: float = 1.0                   # Monaghan viscosity alpha (classic, physics.md §3)
    beta: float = 1.0                    # Monaghan viscosity beta (classic, physics.md §3)
    cfl: float = 0.3                     # Courant number C_cfl of physics.md §9
    n: int = 100                         # resolution: the scene's meaning (particles or per side)
    t_end: float = 0.2                   # end time [s]
    frames: int = 2                      # output times: frames equally spaced in (0, t_end]
    max_steps: int = 10_000_000          # safety stop on the number of steps
    seed: int = 0                        # for scenes that use random numbers
    options: dict = field(default_factory=dict)  # scene-specific knobs, keys fixed by the scene

    def __post_init__(self):
        """Every field checked for type and range: NaN, inf, negative or wrong-typed values of the physical
        knobs are a ConfigError naming the field (bad input, never a run that misbehaves)."""
        if _int(self.dim) not in (1, 2, 3):
            raise ConfigError(f"dim must be 1, 2 or 3, not {self.dim!r}")
        for name in ("box_lo", "box_hi", "walls"):
            val = getattr(self, name)
            if not isinstance(val, (tuple, list)) or len(val) != self.dim:
                raise ConfigError(f"{name} needs {self.dim} entries (written a,b), got {val!r}")
        for name in ("box_lo", "box_hi"):
            for v in getattr(self, name):
                if _real(v) is None or not math.isfinite(v):
                    raise ConfigError(f"{name} must hold finite numbers, not {getattr(self, name)!r}")
        if not all(isinstance(w, (bool, np.bool_)) for w in self.walls):
            raise ConfigError(f"walls must hold true/false per axis, not {self.walls!r}")
        if any(h <= l for l, h in zip(self.box_lo, self.box_hi)):
            raise ConfigError(f"empty box {self.box_lo}..{self.box_hi}")
        for name in ("method", "kernel", "h_mode", "sums", "density", "impedance", "conduction_speed", "gradients"):
            if not isinstance(getattr(self, name), str):
                raise ConfigError(f"{name} must be a name, not {getattr(self, name)!r}")
        if not isinstance(self.methods, (tuple, list)) or not self.methods or \
                not all(isinstance(m, str) for m in self.methods):
            raise ConfigError(f"methods must be one or more names (written a,b), not {self.methods!r}")
        if len(set(self.methods)) != len(self.methods):
            raise ConfigError(f"methods lists a method twice: {','.join(self.methods)}")
        if self.h_mode not in ("constant", "adaptive"):
            raise ConfigError(f"h_mode must be 'constant' or 'adaptive', not {self.h_mode!r}")
        if self.sums not in SUMS:
            raise ConfigError(f"sums must be one of {', '.join(SUMS)}, not {self.sums!r}")
        if self.density not in DENSITIES:
            raise ConfigError(f"density must be one of {', '.join(DENSITIES)}, not {self.density!r}")
        if self.conduction_speed not in CONDUCTIONS:
            raise ConfigError(f"conduction_speed must be one of {', '.join(CONDUCTIONS)}, not {self.conduction_speed!r}")
        if self.impedance not in IMPEDANCES:
            raise ConfigError(f"impedance must be one of {', '.join(IMPEDANCES)}, not {self.impedance!r}")
        if self.gradients not in GRADIENTS:
            raise ConfigError(f"gradients must be one of {', '.join(GRADIENTS)}, not {self.gradients!r}")
        _number(self, "gamma", lo=1.0, lo_open=True)
        _number(self, "eta_h", lo=0.0, lo_open=True)
        _number(self, "alpha", lo=0.0)
        _number(self, "conduction", lo=0.0)
        _number(self, "beta", lo=0.0)
        _number(self, "cfl", lo=0.0, lo_open=True, hi=1.0)
        _number(self, "t_end", lo=0.0, lo_open=True)
        _number(self, "n", lo=1, integer=True)
        _number(self, "frames", lo=1, integer=True)
        _number(self, "max_steps", lo=1, integer=True)
        _number(self, "seed", lo=0, integer=True)
        if not isinstance(self.options, dict):
            raise ConfigError(f"options must be a dict of the scene's own keys, not {type(self.options).__name__}")

    def output_times(self):
        """The frame times: `frames` values equally spaced in (0, t_end], the last exactly t_end."""
        return [self.t_end * (k + 1) / self.frames for k in range(self.frames)]

    def with_overrides(self, pairs):
        """A copy with `key=value` strings (or (key, value) tuples) applied. Top-level fields and the
        scene's own `options` keys are accepted; anything else is a ConfigError naming the key."""
        top, opts = {}, dict(self.options)
        names = {f.name for f in dataclasses.fields(self)} - {"options"}
        for item in pairs:
            key, raw = _split(item)
            if key in names:
                top[key] = _coerce(raw, getattr(self, key), key)
            elif key in opts:
                opts[key] = _coerce(raw, opts[key], key)
            else:
                known = ", ".join(sorted(names | set(opts)))
                raise ConfigError(f"unknown key {key!r}; known keys: {known}")
        return dataclasses.replace(self, **top, options=opts)

    def to_dict(self):
        return dataclasses.asdict(self)


def _split(item):
    if isinstance(item, tuple):
        return item
    if "=" not in item:
        raise ConfigError(f"expected key=value, got {item!r}")
    key, raw = item.split("=", 1)
    return key.strip(), raw.strip()


def _coerce(raw, default, key):
    """Parse `raw` to the type of the default value. Lists (tuples) are written a,b (or (a, b)); each entry
    is parsed as the default's entries are, so `methods=classic,riemann` and `box_hi=0.6,0.6` both work."""
    if not isinstance(raw, str):
        return raw
    try:
        if isinstance(default, bool):
            if raw.lower() in ("1", "true", "yes", "on"):
                return True
            if raw.lower() in ("0", "false", "no", "off"):
                return False
            raise ValueError(raw)
        if isinstance(default, int):
            val = float(raw)
            return int(val) if val.is_integer() else _bad(key, raw, "an integer")
        if isinstance(default, float):
            return float(raw)
        if isinstance(default, tuple):
            text = raw.strip()
            if text[:1] + text[-1:] in ("()", "[]"):
                text = text[1:-1]
            items = [item.strip() for item in text.split(",")]
            if items and items[-1] == "":
                items.pop()  # a trailing comma: "a," is the one-entry list
            if any(item == "" for item in items):
                raise ValueError(raw)
            like = default[0] if default else None
            return tuple(_coerce(item, like, key) for item in items)
        if isinstance(default, str):
            return _unquote(raw)
        if default is None:
            try:
                return ast.literal_eval(raw)
            except (ValueError, SyntaxError):
                return _unquote(raw)
    except (ValueError, SyntaxError, OverflowError):
        _bad(key, raw, f"a {_kind(default)}")
    return raw


def _unquote(text):
    text = text.strip()
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"":
        return text[1:-1]
    return text


def _kind(default):
    if isinstance(default, bool):
        return "true/false value"
    if isinstance(default, (int, float)):
        return "number"
    if isinstance(default, tuple):
        return "list written a,b"
    return type(default).__name__


def _int(v):
    return v if isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) else None


def _real(v):
    return v if isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_)) \
        else None


def _number(cfg, name, *, lo=None, lo_open=False, hi=None, integer=False):
    """Check field `name` of cfg: a finite number (a whole one if `integer`) in [lo, hi] (lo excluded if
    lo_open)."""
    v = getattr(cfg, name)
    what = "a whole number" if integer else "a finite number"
    bound = []
    if lo is not None:
        bound.append(f"{'>' if lo_open else '>='} {lo:g}")
    if hi is not None:
        bound.append(f"<= {hi:g}")
    rule = what + (" " + " and ".join(bound) if bound else "")
    ok = (_int(v) is not None) if integer else (_real(v) is not None and math.isfinite(v))
    if ok and lo is not None:
        ok = v > lo if lo_open else v >= lo
    if ok and hi is not None:
        ok = v <= hi
    if not ok:
        raise ConfigError(f"{name} must be {rule}, not {v!r}")


def _bad(key, raw, what):
    raise ConfigError(f"{key}={raw!r} is not {what}")


