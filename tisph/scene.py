"""The scene contract (style.md §3.2) and the loader.

A scene is a Python module (pure NumPy, no Taichi) with
  a docstring       first line: the summary shown by `python -m tisph --list`
  CONFIG            a tisph.config.SimConfig with every default
  initial_state(cfg) -> InitialState
  exact(cfg, t)     optional: the exact solution, for plots and tests
"""
import dataclasses
import importlib.util
from pathlib import Path
from typing import Optional

import numpy as np

from .errors import ConfigError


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
        """Shapes checked, u derived from p; non-physical states (rho <= 0, p < 0, u < 0, NaN) rejected."""
        x = np.asarray(self.x, float).reshape(len(self.m), cfg.dim)
        n = len(x)
        arrays = dict(v=np.asarray(self.v, float).reshape(n, cfg.dim), m=np.asarray(self.m, float),
                      rho=np.asarray(self.rho, float))
        if (self.p is None) == (self.u is None):
            raise ConfigError("initial state must give exactly one of p and u")
        if self.p is not None:
            _check(np.asarray(self.p, float), "p", lambda a: a >= 0, ">= 0")
        _check(arrays["rho"], "rho", lambda a: a > 0, "> 0")
        _check(arrays["m"], "m", lambda a: a > 0, "> 0")
        u = eos.u_from_p_np(arrays["rho"], self.p) if self.p is not None else np.asarray(self.u, float)
        _check(u, "u", lambda a: a >= 0, ">= 0")
        h = (cfg.eta_h * (arrays["m"] / arrays["rho"]) ** (1.0 / cfg.dim) if self.h is None
             else np.broadcast_to(np.asarray(self.h, float), (n,)).copy())
        _check(h, "h", lambda a: a > 0, "> 0")
        lo, hi = np.asarray(cfg.box_lo), np.asarray(cfg.box_hi)
        outside = np.any((x < lo) | (x > hi), axis=1)
        if outside.any():
            k = int(np.argmax(outside))
            raise ConfigError(f"non-physical initial state: particle {k} at {x[k]} is outside the box")
        return dict(x=x, v=arrays["v"], m=arrays["m"], u=u, h=h, rho=arrays["rho"])


def _check(a, name, ok, what):
    good = np.isfinite(a) & ok(a)
    if not good.all():
        k = int(np.argmin(good))
        raise ConfigError(f"non-physical initial state: particle {k} has {name} = {a[k]} (must be {what})")


@dataclasses.dataclass
class Scene:
    name: str
    path: Path
    summary: str
    doc: str
    config: object
    initial_state: object
    exact: object = None
    module: object = None

    def resolve(self, overrides=()):
        """The scene's CONFIG with `key=value` overrides applied, then the scene's own `configure(cfg)`
        hook if it has one (e.g. a geometry option that sets the box)."""
        cfg = self.config.with_overrides(overrides)
        hook = getattr(self.module, "configure", None)
        return hook(cfg) if hook is not None else cfg


def load_scene(path):
    """Import a scene file by path (importlib, as jax-sph does) and read its explicit names."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"scene file {str(path)!r} not found")
    spec = importlib.util.spec_from_file_location(f"tisph_scene_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for name in ("CONFIG", "initial_state"):
        if not hasattr(module, name):
            raise ConfigError(f"scene {path.name} defines no {name}")
    doc = (module.__doc__ or "").strip()
    return Scene(name=path.stem, path=path, summary=doc.splitlines()[0] if doc else "", doc=doc,
                 config=module.CONFIG, initial_state=module.initial_state,
                 exact=getattr(module, "exact", None), module=module)
