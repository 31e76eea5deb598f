"""SPH smoothing kernels W(r, h) by name (physics.md §1), dimension-generic.

Each kernel offers two `ti.func`s on the squared distance r2 = |x_ij|^2 (so the Gaussian needs no sqrt):
  w(r2, h) -> W(r, h)     (from w_ih(r2, ih) -> W(r, 1/ih), for callers that hold ih = 1/h per particle)
  f(r2, h) -> F <= 0 with grad_i W_ij = F * x_ij, x_ij = x_i - x_j; F = W'(r)/r for every kernel but
  `gaussian-tc`, whose gradient is held at its peak near r = 0 (see there).
Both are exactly 0 at and beyond the support radius `support * h` (branch-free `ti.select`, so the pair loops
vectorise). The normalisation sigma_d depends on `dim` only and is a Python number fixed at construction
(SWIFT's kernel tables; TrixiParticles' normalization_factor).
"""
import math

import taichi as ti

from ..backend import is_f64


@ti.func
def exp_neg(x):
    """exp(x) for x <= 0 (clamped at -80), branch-free: 2^n p(r) with |r| <= ln2/2, Cody-Waite split.

    A polynomial instead of the libm call (i) lets LLVM vectorise the pair loop (docs/performance.md §2) and
    (ii) runs in f64 on Vulkan, whose SPIR-V has no 64-bit Exp. Degree 11 (f64, rel. error ~2e-16) or 6
    (f32, ~1e-7)."""
    xx = ti.max(x, -80.0)
    n = ti.floor(xx * 1.4426950408889634 + 0.5)
    r = xx - n * 0.693145751953125 - n * 1.4286068203094173e-06
    res = 0.0
    if ti.static(is_f64()):
        pp = 1.0 / 39916800.0
        for c in ti.static([1.0 / 3628800.0, 1.0 / 362880.0, 1.0 / 40320.0, 1.0 / 5040.0, 1.0 / 720.0,
                            1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0]):
            pp = pp * r + c
        res = pp * ti.bit_cast((ti.cast(n, ti.i64) + 1023) << 52, ti.f64)
    else:
        pp = 1.0 / 720.0
        for c in ti.static([1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0]):
            pp = pp * r + c
        res = pp * ti.bit_cast((ti.cast(n, ti.i32) + 127) << 23, ti.f32)
    return res


@ti.func
def _pow(a, d: ti.template()):
    """a^d for a compile-time integer d >= 1 (used with a = 1/h: no division)."""
    res = a
    for _ in ti.static(range(d - 1)):
        res = res * a
    return res


class _Kernel:
    """What every kernel shares: `w` from the kernel's `w_ih` (W for a caller that holds 1/h: the pixel gather
    of render/grid.py) and `f_inv_r`, the gradient factor F for a caller that already holds 1/r."""

    @ti.func
    def w(self, r2, h):
        """W(r, h): the only division, 1/h (divisions dominate the pair loop's cost, docs/performance.md §4)."""
        return self.w_ih(r2, 1.0 / h)

    @ti.func
    def f_inv_r(self, r2, inv_r, h):
        """F of `f(r2, h)`; inv_r = 1/r (0 for the self pair) is there for kernels that can use it."""
        return self.f(r2, h)


@ti.data_oriented
class Gaussian(_Kernel):
    """The paper's kernel, eq. (4): W = sigma_d h^-d exp(-q^2), q = r/h, sigma_d = pi^(-d/2).

    Truncated at q = 3 and NOT renormalised: the truncation loses a fraction erfc(3) ~ 2.2e-5 (1D),
    exp(-9) ~ 1.2e-4 (2D), ~5.2e-4 (3D) of the integral, as in the paper; tests assert int W = 1 to that."""
    support = 3.0

    def __init__(self, dim):
        self.dim = dim
        self.sigma = math.pi ** (-dim / 2.0)
        self.mass_defect = {1: math.erfc(3.0), 2: math.exp(-9.0),
                            3: math.erfc(3.0) + 6.0 / math.sqrt(math.pi) * math.exp(-9.0)}[dim]

    @ti.func
    def w_ih(self, r2, ih):
        q2 = r2 * ih * ih
        return ti.select(q2 < 9.0, self.sigma * _pow(ih, self.dim) * exp_neg(-q2), 0.0)

    @ti.func
    def f(self, r2, h):
        ih = 1.0 / h
        ih2 = ih * ih
        q2 = r2 * ih2
        return ti.select(q2 < 9.0, -2.0 * ih2 * self.sigma * _pow(ih, self.dim) * exp_neg(-q2), 0.0)


@ti.data_oriented
class CubicSpline(_Kernel):
    """Monaghan & Lattanzio (1985) M4 B-spline, support 2h; sigma_d = 2/3, 10/(7 pi), 1/pi."""
    support = 2.0
    mass_defect = 0.0

    def __init__(self, dim):
        self.dim = dim
        self.sigma = {1: 2.0 / 3.0, 2: 10.0 / (7.0 * math.pi), 3: 1.0 / math.pi}[dim]

    @ti.func
    def w_ih(self, r2, ih):
        q = ti.sqrt(r2) * ih
        t = ti.max(2.0 - q, 0.0)
        inner = 1.0 - 1.5 * q * q + 0.75 * q * q * q
        return self.sigma * _pow(ih, self.dim) * ti.select(q < 1.0, inner, 0.25 * t * t * t)

    @ti.func
    def f(self, r2, h):
        ih = 1.0 / h
        q = ti.sqrt(r2) * ih
        t = ti.max(2.0 - q, 0.0)
        # F = W'(r)/r = sigma h^-d (dW/dq) / (q h^2); the inner branch divides analytically by q (finite at
        # r = 0), the outer has q >= 1
        inner = -3.0 + 2.25 * q
        outer = -0.75 * t * t / ti.max(q, 1.0)
        return self.sigma * _pow(ih, self.dim + 2) * ti.select(q < 1.0, inner, outer)


@ti.data_oriented
class WendlandC2(_Kernel):
    """Wendland (1995) C2, support 2h (Dehnen & Aly 2012, table 1): 1D 5/8 (1-q/2)^3 (1.5q+1);
    2D/3D sigma (1-q/2)^4 (2q+1), sigma = 7/(4 pi), 21/(16 pi)."""
    support = 2.0
    mass_defect = 0.0

    def __init__(self, dim):
        self.dim = dim
        self.sigma = {1: 5.0 / 8.0, 2: 7.0 / (4.0 * math.pi), 3: 21.0 / (16.0 * math.pi)}[dim]

    @ti.func
    def w_ih(self, r2, ih):
        q = ti.sqrt(r2) * ih
        t = ti.max(1.0 - 0.5 * q, 0.0)
        shape = 0.0
        if ti.static(self.dim == 1):
            shape = t * t * t * (1.5 * q + 1.0)
        else:
            shape = t * t * t * t * (2.0 * q + 1.0)
        return self.sigma * _pow(ih, self.dim) * shape

    @ti.func
    def f(self, r2, h):
        ih = 1.0 / h
        q = ti.sqrt(r2) * ih
        t = ti.max(1.0 - 0.5 * q, 0.0)
        # dW/dq = -3q t^2 (1D) or -5q t^3 (2D/3D); F = dW/dq / (h r) = dW/dq / (q h^2)
        shape = 0.0
        if ti.static(self.dim == 1):
            shape = -3.0 * t * t
        else:
            shape = -5.0 * t * t * t
        return self.sigma * _pow(ih, self.dim + 2) * shape


@ti.data_oriented
class GaussianTC(_Kernel):
    """tisph's Gaussian: the paper's kernel (eq. 4) made smooth at its cut-off, with the Thomas & Couchman
    (1992, MNRAS 257, 11) gradient near r = 0. The implosion's default.

    W = sigma h^-d [exp(-q^2) - e^-9 (10 - q^2)] for q = r/h < 3, else 0: the subtracted term (at most 1.2e-3
    of the peak) makes W and its gradient vanish at q = 3, so W is C^1 where the paper's truncated Gaussian
    jumps by e^-9 sigma h^-d. A pair at the cut-off then contributes nothing either side of it, and the
    round-off that decides on which side it lies (different for a particle and its mirror image) cannot
    change a sum by more than round-off: the x <-> y symmetry of the implosion survives long runs. sigma is
    the exact normalisation of this W (int W = 1 to round-off, no truncation defect).

    The gradient: inside the radius of its steepest slope, q < q_c = 1/sqrt(2) (the inflection point), |dW/dr|
    is held at its value at q_c instead of falling to 0 at r = 0. Why (docs/clumping.md): the Gaussian's
    gradient vanishes as r -> 0, so nothing pushes two particles that meet apart; under compression at
    constant h (the implosion's corner: h = 3 local spacings) the Riemann methods' pressure conduction removes
    the pressure excess of an approaching pair, and pairs collapse to 1e-5 dx. With the held gradient every
    pair closer than q_c h repels with the largest pair force the kernel has. The gradient is still odd and
    the same in the momentum and energy equations, so momentum and total energy stay conserved to round-off;
    the momentum equation is no longer the exact derivative of the summation density (as in Thomas &
    Couchman). On a lattice with h = 1.3 dx every neighbour is at q >= 0.77 > q_c."""
    support = 3.0
    mass_defect = 0.0
    core_q = 0.7071067811865476  # q_c = 1/sqrt(2): |W'| is held at its value there for q < q_c
    E9 = math.exp(-9.0)

    def __init__(self, dim):
        self.dim = dim
        e9, rp = self.E9, math.sqrt(math.pi)
        integral = {1: rp * math.erf(3.0) - 42.0 * e9,                      # int over |q| < 3 of the bracket
                    2: math.pi * (1.0 - 50.5 * e9),
                    3: math.pi * rp * math.erf(3.0) - (6.0 + 165.6) * math.pi * e9}[dim]
        self.sigma = 1.0 / integral
        self.held = math.exp(-0.5) - e9  # the bracket's q^2-derivative at q_c, times -1

    @ti.func
    def w_ih(self, r2, ih):
        q2 = r2 * ih * ih
        return ti.select(q2 < 9.0, self.sigma * _pow(ih, self.dim) * (exp_neg(-q2) - self.E9 * (10.0 - q2)), 0.0)

    @ti.func
    def _f(self, q2, ih, q_c_over_q):
        """F = W'(r)/r = -2 sigma h^-(d+2) (exp(-q^2) - e^-9); held W'(r) = W'(r_c) inside q_c gives
        F = F(q_c) q_c / q."""
        base = -2.0 * ih * ih * self.sigma * _pow(ih, self.dim)
        return ti.select(q2 < 9.0, ti.select(q2 < 0.5, base * self.held * q_c_over_q,
                                             base * (exp_neg(-q2) - self.E9)), 0.0)

    @ti.func
    def f(self, r2, h):
        ih = 1.0 / h
        q2 = r2 * ih * ih
        # q_c / q by rsqrt (no division); q2 floored at 1e-12 so the self pair, x_ij = 0, stays finite in f32
        return self._f(q2, ih, self.core_q * ti.rsqrt(ti.max(q2, 1e-12)))

    @ti.func
    def f_inv_r(self, r2, inv_r, h):
        """F with q_c/q = q_c h / r from the caller's 1/r (the force pass has it: no extra sqrt or division per
        pair); 0 for the self pair (inv_r = 0), whose x_ij = 0 anyway."""
        ih = 1.0 / h
        return self._f(r2 * ih * ih, ih, self.core_q * h * inv_r)

KERNELS = {"gaussian": Gaussian, "cubic": CubicSpline, "wendland2": WendlandC2, "gaussian-tc": GaussianTC}


def make_kernel(name, dim):
    """The kernel named `name` for dimension `dim`; a ConfigError lists the known names."""
    from ..errors import ConfigError
    if name not in KERNELS:
        raise ConfigError(f"unknown kernel {name!r}; choose one of {', '.join(KERNELS)}")
    return KERNELS[name](dim)
