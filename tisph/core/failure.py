"""Failure detection, physics.md §10: a non-finite value, rho <= 0, p < 0, u < 0, or a particle outside a wall.

`first_bad` is one parallel pass that returns the lowest bad memory index (an integer atomic min, so the
answer is deterministic) or -1; `diagnose` names the field on the host.
"""
import math

import taichi as ti

from ..backend import is_f64


@ti.func
def is_finite(q):
    """Not inf or NaN, from the exponent bits (all ones), so that fast-math cannot fold the test away."""
    ok = True
    if ti.static(is_f64()):
        ok = ((ti.bit_cast(q, ti.i64) >> 52) & 0x7FF) != 0x7FF
    else:
        ok = ((ti.bit_cast(q, ti.i32) >> 23) & 0xFF) != 0xFF
    return ok


@ti.data_oriented
class FailureCheck:
    def __init__(self, box):
        self.dim, self.lo, self.hi, self.walls = box.dim, list(box.lo), list(box.hi), box.walls

    @ti.func
    def is_bad(self, r: ti.template(), i):
        ok = is_finite(r.rho[i]) & is_finite(r.u[i]) & is_finite(r.p[i])
        ok = ok & (r.rho[i] > 0.0) & (r.u[i] >= 0.0) & (r.p[i] >= 0.0)
        for d in ti.static(range(self.dim)):
            ok = ok & is_finite(r.x[i][d]) & is_finite(r.v[i][d])
            if ti.static(self.walls[d]):
                ok = ok & (r.x[i][d] >= self.lo[d]) & (r.x[i][d] <= self.hi[d])
        return not ok

    @ti.kernel
    def first_bad(self, r: ti.template()) -> ti.i32:
        bad = r.n
        for i in range(r.n):
            if self.is_bad(r, i):
                ti.atomic_min(bad, i)
        return -1 if bad == r.n else bad

    def diagnose(self, r, i, eos):
        """(field, value) of the first violated condition of particle i (memory index)."""
        x = r.x[i].to_numpy().tolist()
        v = r.v[i].to_numpy().tolist()
        rho, u, p = float(r.rho[i]), float(r.u[i]), float(r.p[i])
        for name, val in (("x", x), ("v", v)):
            if not all(math.isfinite(c) for c in val):
                return name, val
        for name, val in (("rho", rho), ("u", u), ("p", p)):
            if not math.isfinite(val):
                return name, val
        if rho <= 0:
            return "rho", rho
        if u < 0:
            return "u", u
        if p < 0:
            return "p", p
        return "x (outside the walls)", x
