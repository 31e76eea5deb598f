"""Errors that tisph reports to the user as one clear line (the CLI prints them without a traceback)."""


class TisphError(Exception):
    """A user-facing problem: bad input, a missing backend, a failed run. The message names it."""


class ConfigError(TisphError):
    """An unknown key, an invalid name (method, kernel, backend) or a non-physical setting."""


class OutputError(TisphError):
    """An output could not be written (disk full, a file limit, a directory that went away): the run stops
    there, and what was written before stays intact (every file is written under a temporary name first)."""


class BackendError(TisphError):
    """The requested Taichi backend or precision is not available on this machine."""


class SimulationFailure(TisphError):
    """A run broke the failure definition of physics.md §10 (non-finite value, rho <= 0, p < 0, u < 0, or a
    particle outside the walls). Carries where and when, so that callers can report and keep outputs."""

    def __init__(self, *, step, time, particle, field, value, position=None, method=None):
        self.step, self.time, self.particle, self.field, self.value = step, time, particle, field, value
        self.position, self.method = position, method
        where = f" at x = {position}" if position is not None else ""
        who = f"{method}: " if method else ""
        super().__init__(f"{who}run failed at step {step}, t = {time:.6g}: particle {particle} has "
                         f"{field} = {value}{where}")

    def __reduce__(self):  # keyword-only arguments: rebuilt from them (a worker process sends it back)
        return (_simulation_failure, (dict(step=self.step, time=self.time, particle=self.particle, field=self.field,
                                           value=self.value, position=self.position, method=self.method),))


def _simulation_failure(kw):
    return SimulationFailure(**kw)


class StepLimitReached(TisphError):
    """The run reached cfg.max_steps before its end time: a requested stop, not a failure."""
