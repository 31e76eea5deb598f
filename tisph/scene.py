"""The scene contract and the loader: every name tisph reads from a scene file is listed here, once.

A scene is a Python module (pure NumPy, no Taichi: importing it starts no runtime) with

  a docstring          its first line is the summary shown by `python -m tisph --list`
  CONFIG               a tisph.config.SimConfig with every default
  initial_state(cfg)   -> InitialState, the particles at t = 0

and any of the optional hooks in HOOKS below (each read by `load_scene` into `Scene.hooks`; a scene that
defines none of them still runs). Code asks for a hook with `scene.hook(name)`, never through the module.
"""
import dataclasses
import importlib.util
from pathlib import Path
from typing import Optional

import numpy as np

from .config import SimConfig
from .errors import ConfigError, TisphError

SCENES_DIR = Path(__file__).resolve().parent.parent / "scenes"  # the repository's scenes (the one place)

HOOKS = {
    "configure": "configure(cfg, given) -> cfg: settings that follow from others (the box of a geometry, a "
                 "preset's end time); `given` is the set of keys the user set on the command line",
    "REPORT": "name of the post-run report, a key of tisph.reports.REPORTS ('tube', 'implosion')",
    "exact": "exact(cfg, x, t) -> (rho, v, p) arrays at the 1D coordinates x, or None if the problem has no "
             "closed-form solution",
    "exact_solver": "exact_solver(cfg) -> analysis.exact_riemann.ExactRiemann: star state and wave positions "
                    "(the contact-blip metric)",
    "L1_WINDOW": "(x_lo, x_hi): where 1D L1 errors are taken (away from the walls' reflections)",
    "symmetry_error": "symmetry_error(state) -> float: the scene's own symmetry defect (e.g. x<->y mirror), "
                      "recorded in diagnostics.csv at every output",
    "exact_diagonal": "exact_diagonal(cfg, s, t) -> (rho, v, p) along the box diagonal at arc length s, valid "
                      "while the waves are 1D there (the implosion's early-time check)",
    "diagonal_solver": "diagonal_solver(cfg) -> analysis.exact_riemann.ExactRiemann of the planar problem along "
                       "the box diagonal, in the coordinate -s (the implosion: its two states and wave positions)",
    "on_diagonal": "on_diagonal(cfg, x) -> (bool array, s): the particles on the box diagonal that exact_diagonal "
                   "describes, and their arc length s",
    "error_norms": "error_norms(cfg, state) -> dict name -> float: the scene's errors against its exact "
                   "solution (e.g. L1 of the azimuthal velocity of a vortex, a blast's shock radius)",
    "low_region": "low_region(cfg, x) -> bool array: particles that start in the low-density gas (e.g. "
                  "the implosion's diamond; contact diagnostics)",
}


@dataclasses.dataclass
class InitialState:
    """Particles at t = 0. x, v: (N, dim); m, rho: (N,); either p or u: (N,); h optional (N,).
    rho is the nominal density of the state a particle belongs to: it converts p to u (the summation density
    is computed by the solver) and sets h = eta_h (m/rho)^(1/dim) when h is not given."""
    x: np.ndarray
    v: np.ndarray
    m: np.ndarray
    rho: np.ndarray
    p: Optional[np.ndarray] = None
    u: Optional[np.ndarray] = None
    h: Optional[np.ndarray] = None

    def validated(self, cfg, eos):
        """Shapes checked, u derived from p; non-physical states (rho <= 0, p < 0, u < 0, NaN or inf in any
        array, a particle outside the box) rejected with a ConfigError naming the particle."""
        m = _array(self.m, "m")
        if m.ndim != 1:
            raise ConfigError(f"initial state: m must be a 1-d array (one mass per particle), got shape {m.shape}")
        n, dim = len(m), cfg.dim
        if n == 0:
            raise ConfigError("initial state has 0 particles")
        x = _shaped(self.x, "x", n, dim)
        arrays = dict(v=_shaped(self.v, "v", n, dim), m=m, rho=_shaped(self.rho, "rho", n))
        if (self.p is None) == (self.u is None):
            raise ConfigError("initial state must give exactly one of p and u")
        _check(x, "x", lambda a: np.ones(a.shape[0], bool), "finite")
        _check(arrays["v"], "v", lambda a: np.ones(a.shape[0], bool), "finite")
        p = None if self.p is None else _shaped(self.p, "p", n)
        if p is not None:
            _check(p, "p", lambda a: a >= 0, ">= 0")
        _check(arrays["rho"], "rho", lambda a: a > 0, "> 0")
        _check(arrays["m"], "m", lambda a: a > 0, "> 0")
        with np.errstate(all="ignore"):
            u = eos.u_from_p_np(arrays["rho"], p) if p is not None else _shaped(self.u, "u", n)
        _check(u, "u", lambda a: a >= 0, ">= 0")
        if cfg.density == "energy":  # rho_i = q_i / u_i (tisph/physics/density.py)
            _check(u, "u", lambda a: a > 0, "> 0 for the energy-weighted density, density=energy; "
                   "cold gas needs density=mass")
        if self.h is None:
            h = cfg.eta_h * (arrays["m"] / arrays["rho"]) ** (1.0 / cfg.dim)
        else:
            h = _array(self.h, "h")
            if h.ndim > 1 or (h.ndim == 1 and len(h) not in (1, n)):
                raise ConfigError(f"initial state: h must be one value or one per particle ({n}), got shape "
                                  f"{h.shape}")
            h = np.broadcast_to(h, (n,)).copy()
        _check(h, "h", lambda a: a > 0, "> 0")
        lo, hi = np.asarray(cfg.box_lo), np.asarray(cfg.box_hi)
        outside = np.any((x < lo) | (x > hi), axis=1)
        if outside.any():
            k = int(np.argmax(outside))
            raise ConfigError(f"non-physical initial state: particle {k} at {x[k]} is outside the box")
        return dict(x=x, v=arrays["v"], m=arrays["m"], u=u, h=h, rho=arrays["rho"])


def _array(a, name):
    try:
        return np.asarray(a, float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"initial state: {name} is not an array of numbers ({exc})") from None


def _shaped(a, name, n, dim=None):
    """`a` as float (n,) (dim None) or (n, dim); (n,) is accepted for (n, 1) in 1D. Else a ConfigError."""
    if a is None:
        raise ConfigError(f"initial state: {name} is missing")
    arr = _array(a, name)
    want = (n,) if dim is None else (n, dim)
    if arr.shape == want:
        return arr
    if dim == 1 and arr.shape == (n,):
        return arr.reshape(n, 1)
    raise ConfigError(f"initial state: {name} has shape {arr.shape}, expected {want} ({n} particles"
                      + (f", dim = {dim})" if dim else ")"))


def _check(a, name, ok, what):
    with np.errstate(invalid="ignore"):
        fin = np.isfinite(a) if a.ndim == 1 else np.isfinite(a).all(axis=1)
        good = fin & ok(a)
    if not good.all():
        k = int(np.argmin(good))
        val = a[k].tolist() if a.ndim > 1 else a[k]
        raise ConfigError(f"non-physical initial state: particle {k} has {name} = {val} (must be {what})")


@dataclasses.dataclass
class Scene:
    name: str
    path: Path
    summary: str
    doc: str
    config: object
    initial_state: object
    hooks: dict = dataclasses.field(default_factory=dict)
    module: object = None  # the imported module (for scene-specific tests only; tisph reads `hooks`)

    def hook(self, name, needed_by=None):
        """The scene's optional hook `name` (a key of HOOKS), or None; with `needed_by`, a missing hook is a
        ConfigError saying who needs it."""
        if name not in HOOKS:
            raise KeyError(f"{name!r} is not a scene hook; known: {', '.join(HOOKS)}")
        value = self.hooks.get(name)
        if value is None and needed_by:
            raise ConfigError(f"scene {self.name} defines no {name}, which {needed_by} needs ({HOOKS[name]})")
        return value

    @property
    def exact(self):
        return self.hook("exact")

    def resolve(self, overrides=()):
        """The scene's CONFIG with `key=value` overrides applied, then the scene's `configure(cfg, given)`
        hook if it has one (e.g. a geometry option that sets the box)."""
        cfg = self.config.with_overrides(overrides)
        given = frozenset(_key(item) for item in overrides)
        hook = self.hook("configure")
        if hook is None:
            return cfg
        out = self._call(hook, "configure", cfg, given)
        if not isinstance(out, SimConfig):
            raise ConfigError(f"scene {self.path}: configure returned {type(out).__name__}, not a SimConfig")
        return out

    def initial(self, cfg):
        """The scene's initial state for `cfg`, checked to be an InitialState (its arrays are checked by
        `InitialState.validated`); a scene whose initial_state raises is a ConfigError naming it."""
        st = self._call(self.initial_state, "initial_state", cfg)
        if not isinstance(st, InitialState):
            raise ConfigError(f"scene {self.path}: initial_state returned {type(st).__name__}, not a "
                              f"tisph.scene.InitialState")
        return st

    def _call(self, fn, what, *args):
        """Call the scene's function `fn`: a TisphError passes through, any other exception becomes one line
        naming the scene file, the function, the line and the exception."""
        try:
            return fn(*args)
        except TisphError:
            raise
        except Exception as exc:
            raise ConfigError(f"scene {self.path}: {what} raised {_describe(exc, self.path)}") from None


def _key(item):
    return item[0] if isinstance(item, tuple) else str(item).split("=", 1)[0].strip()


def _describe(exc, path):
    """'TypeName: message (line N)' with the line of the scene file where it was raised, if in the file."""
    import traceback
    line = None
    for frame in traceback.extract_tb(exc.__traceback__):
        if Path(frame.filename).resolve() == Path(path).resolve():
            line = frame.lineno
    if isinstance(exc, SyntaxError):  # its message names the file and line already
        line = None
    msg = " ".join(str(exc).split()) or "(no message)"
    return f"{type(exc).__name__}: {msg}" + (f" (line {line})" if line else "")


def load_scene(path):
    """Import a scene file by path (importlib, as jax-sph does) and read its explicit names. A missing file,
    a file that is not .py, one that raises on import, or one whose CONFIG / initial_state are not what the
    contract says are ConfigErrors naming the file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"scene file {str(path)!r} not found")
    if path.suffix != ".py":
        raise ConfigError(f"scene file {str(path)!r} is not a Python file (.py)")
    spec = importlib.util.spec_from_file_location(f"tisph_scene_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except TisphError as exc:
        raise ConfigError(f"scene file {path} cannot be loaded: {exc}") from None
    except Exception as exc:  # a scene is user code: any error while importing it is one line
        raise ConfigError(f"scene file {path} cannot be loaded: {_describe(exc, path)}") from None
    for name in ("CONFIG", "initial_state"):
        if not hasattr(module, name):
            raise ConfigError(f"scene {path.name} defines no {name}")
    if not isinstance(module.CONFIG, SimConfig):
        raise ConfigError(f"scene {path.name}: CONFIG is a {type(module.CONFIG).__name__}, not a "
                          f"tisph.config.SimConfig")
    if not callable(module.initial_state):
        raise ConfigError(f"scene {path.name}: initial_state is not a function")
    for name in HOOKS:
        value = getattr(module, name, None)
        if value is not None and name not in ("REPORT", "L1_WINDOW") and not callable(value):
            raise ConfigError(f"scene {path.name}: {name} must be a function ({HOOKS[name]})")
    doc = (module.__doc__ or "").strip()
    return Scene(name=path.stem, path=path, summary=doc.splitlines()[0] if doc else "", doc=doc,
                 config=module.CONFIG, initial_state=module.initial_state,
                 hooks={k: getattr(module, k) for k in HOOKS if hasattr(module, k)}, module=module)
