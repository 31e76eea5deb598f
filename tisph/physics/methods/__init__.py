"""METHODS: name -> method class. The CLI's choices and the parametrised tests read this registry."""
from .classic import Classic
from .riemann import Riemann, RiemannAcoustic, RiemannPaper
from .riemann_muscl import RiemannMUSCL, RiemannMUSCLCorrected

METHODS = {cls.name: cls for cls in (Classic, Riemann, RiemannPaper, RiemannAcoustic, RiemannMUSCL, RiemannMUSCLCorrected)}


def make_method(name, **kw):
    from ...errors import ConfigError
    if name not in METHODS:
        raise ConfigError(f"unknown method {name!r}; choose one of {', '.join(METHODS)}")
    return METHODS[name](**kw)
