"""Neighbour sums: plain float sums, or order-independent fixed-point sums that keep a mirror symmetry exact.

A float sum depends on the order of its terms, and the neighbour loop visits the neighbours of a particle and
of its mirror image in different orders (rows of cells along axis 0, memory order inside a cell). So two
mirror-image particles get forces that differ in the last bit, and on an unstable interface (the implosion's
contact, a Richtmyer-Meshkov problem) that seed grows by 1e9 by t = 0.6 at n = 161 (docs/symmetry.md).

`sums = "exact"`: each pair term t of a quantity q is rounded to a whole number of units 2^-e_q (an odd rounding,
t and -t give opposite integers: to nearest in f64, toward zero in f32; `_whole_units`) and summed in 64-bit
integers. Integer addition is associative, so the sum, and everything computed from it, is the same for every
order of the neighbours: the state of a mirror-symmetric problem stays bitwise symmetric, and runs are bitwise
reproducible for any thread count or memory order. This is how molecular dynamics codes make GPU forces
reproducible (AMBER's SPFP: Le Grand, Goetz & Walker 2013, Comput. Phys. Commun. 184, 374). Mirror-exact pair
arithmetic also needs IEEE arithmetic without contraction (a*a + b*b may otherwise become fma(a, a, b*b), which
is not symmetric in a and b): exact sums run with fast-math off (`fast_math_for`).

The unit of q is global, a power of two chosen so that the largest |term| of the pass is 2^48 units: up to 2^12
terms of 2^50 units (the most a kept pass has) fit in an int64, and the sum resolves 2^-48 = 3.6e-15 of the
largest term anywhere, the round-off of a float sum of about 30 terms. Each pass records its largest |term| per
quantity (an integer max of the IEEE bit pattern: exact and order-independent); a pass whose largest term lies
outside [2^40, 2^50] units (the first one, or after its largest term grew 4x or shrank 256x) is re-run with the
unit fixed from its own largest term. The decision depends only on the state, so it is deterministic. A term
that is not finite makes the particle's sum NaN, so the failure check (core/failure.py) still sees it.

The modes are `tisph.config.SUMS`. `sums = "float"` (the default) compiles to the plain float accumulation: none
of the above is in the code.
"""
import math

import numpy as np
import taichi as ti

from ..backend import float_bits_int, is_f64, np_float

_TARGET, _LO, _HI = 48, 40, 50  # log2 of the largest term in units: aimed at, and the accepted range
_ROUND = 1.5 * 2.0 ** 52         # f64: x + _ROUND rounds x to a whole number, for |x| < 2^51 (see _whole_units)
_ROUND_BITS = int(np.float64(_ROUND).view(np.int64))  # its bit pattern


def fast_math_for(sums):
    """The backend.init fast_math for a run with these sums: None (tisph's default) or False (exact sums)."""
    return False if sums == "exact" else None


@ti.data_oriented
class PairSums:
    """The accumulators of one pass's neighbour sums. `shapes` names each summed quantity with its shape
    (() scalar, (d,) vector, (d, d) matrix); `extra` adds plain accumulator fields (name -> Taichi type) that
    the pass keeps itself (a max, a count). `zero()` is a particle's cleared accumulator struct."""

    def __init__(self, exact, shapes, extra=None):
        self.exact = bool(exact)
        self.names = list(shapes)
        self.index = {name: k for k, name in enumerate(self.names)}
        self.shapes = dict(shapes)
        self.bits = float_bits_int()
        self.f64 = is_f64()  # the precision, asked once (the rounding, the exponent range, the top bits)
        fields = {}
        for name in self.names:
            fields[name] = self._type(name, ti.i64 if self.exact else float)
            if self.exact:
                fields["top_" + name] = self.bits
        fields.update(extra or {})
        self.acc_t = ti.types.struct(**fields)
        self._zero = {name: 0 for name in fields}
        if self.exact:
            nq = len(self.names)
            self.unit = ti.field(float, shape=nq)      # 2^e_q: units per 1 of q
            self.inv_unit = ti.field(float, shape=nq)  # 2^-e_q
            self.top = ti.field(self.bits, shape=nq)   # this pass's largest |term| of q (bit pattern)
            self._unit_np = np.ones(nq)
            self._e_max = 1000 if self.f64 else 100    # 2^e stays a finite float
            self._set_units()

    @property
    def units(self):
        """The units now (restart state: a continued run must use the units the first run had), or None."""
        return self._unit_np.copy() if self.exact else None

    def restore_units(self, units):
        if self.exact and units is not None and len(units) == len(self._unit_np):
            self._unit_np = np.asarray(units, np.float64).copy()
            self._set_units()

    def _set_units(self):
        self._write_units(self._unit_np.astype(np_float()), (1.0 / self._unit_np).astype(np_float()))

    @ti.kernel
    def _write_units(self, unit: ti.types.ndarray(), inv_unit: ti.types.ndarray()):
        # one kernel for both fields (two from_numpy calls compile one kernel each, per PairSums)
        for k in range(self.unit.shape[0]):
            self.unit[k], self.inv_unit[k] = unit[k], inv_unit[k]

    def _type(self, name, dtype):
        shape = self.shapes[name]
        if len(shape) == 0:
            return dtype
        if len(shape) == 1:
            return ti.types.vector(shape[0], dtype)
        return ti.types.matrix(shape[0], shape[1], dtype)

    @ti.func
    def zero(self):
        return self.acc_t(**self._zero)

    @ti.func
    def add(self, acc: ti.template(), name: ti.template(), term):
        """acc[name] += term (in whole units, for exact sums)."""
        if ti.static(self.exact):
            k = ti.static(self.index[name])
            acc[name] += self._whole_units(term * self.unit[k])
            b = ti.bit_cast(self._largest(ti.abs(term), name), self.bits)
            acc["top_" + name] = ti.select(b > acc["top_" + name], b, acc["top_" + name])
        else:
            acc[name] += term

    @ti.func
    def _whole_units(self, x):
        """x (scalar, vector or matrix, in units) rounded to whole units as int64, an odd rounding: -x gives the
        opposite integer. f64: to nearest, ties to even, by adding 1.5 2^52 (the sum's ulp is 1 for |x| < 2^51) and
        reading the bit pattern: IEEE arithmetic that vectorises, where a float -> int64 conversion is one scalar
        instruction per lane without AVX-512 (implosion n = 321, riemann: density pass 40-49 -> 28 ms, force pass
        112-116 -> 99 ms; benchmarks/NOTES.md, ninth session). The accepted range (largest term <= 2^50 units)
        keeps every term of a pass that is kept inside 2^51; a larger or non-finite term gives a wrong integer
        only in a pass that is re-run or reported NaN. f32 (no 2^52 in its mantissa): truncation toward zero."""
        if ti.static(self.f64):
            return ti.bit_cast(x + _ROUND, ti.i64) - ti.i64(_ROUND_BITS)
        else:
            return ti.cast(x, ti.i64)

    @ti.func
    def _largest(self, mag, name: ti.template()):
        if ti.static(len(self.shapes[name]) > 0):
            return mag.max()
        else:
            return mag

    @ti.func
    def value(self, acc: ti.template(), name: ti.template()):
        """The sum as a float (NaN where a term was not finite); records the pass's largest term."""
        if ti.static(self.exact):
            return self._exact_value(acc, name)
        else:
            return acc[name]

    @ti.func
    def _exact_value(self, acc: ti.template(), name: ti.template()):
        k = ti.static(self.index[name])
        top = acc["top_" + name]
        ti.atomic_max(self.top[k], top)
        bad = top >= ti.bit_cast(ti.cast(ti.math.inf, float), self.bits)
        return ti.select(bad, ti.math.nan, ti.cast(acc[name], float) * self.inv_unit[k])

    @ti.func
    def reset(self):
        """Call at the top of the pass's kernel, before its loop."""
        if ti.static(self.exact):
            for k in ti.static(range(len(self.names))):
                self.top[k] = 0

    def settle(self):
        """After an exact pass: True if it must run again with new units (its largest term left [2^40, 2^50]
        units); the units are then set from this pass's largest terms. Always False for float sums."""
        if not self.exact:
            return False
        # element reads: ~5 us each, against ~200 us for a to_numpy (a kernel launch with an array argument)
        bits = np.array([self.top[k] for k in range(len(self.names))], np.int64 if self.f64 else np.int32)
        top = bits.view(np.float64 if self.f64 else np.float32).astype(np.float64)
        again = False
        for k, m in enumerate(top):
            if not math.isfinite(m) or m == 0.0:
                continue  # a failure (the check reports it) or no term at all: nothing to scale
            units = m * self._unit_np[k]
            if not 2.0 ** _LO <= units <= 2.0 ** _HI:
                e = min(max(_TARGET - math.ceil(math.log2(m)), -self._e_max), self._e_max)
                again = again or self._unit_np[k] != 2.0 ** e
                self._unit_np[k] = 2.0 ** e
        if again:
            self._set_units()
        return again
