"""Smoothing kernels (physics.md §1): normalisation, odd gradient, compact support, gradient = dW/dr, per dim."""

import numpy as np
import pytest
import taichi as ti

from tisph.physics.kernels import KERNELS, make_kernel

H = 0.37  # any h: the tests are scale-free


def _eval(kern, pts, h):
    """W and grad W = F x at points pts (M, dim), evaluated by the Taichi kernel functions."""
    dim = pts.shape[1]
    xs = ti.Vector.field(dim, float, shape=len(pts))
    w = ti.field(float, shape=len(pts))
    g = ti.Vector.field(dim, float, shape=len(pts))
    xs.from_numpy(pts)
    n = len(pts)

    @ti.kernel
    def run():
        for i in range(n):
            r2 = xs[i].dot(xs[i])
            w[i] = kern.w(r2, h)
            g[i] = kern.f(r2, h) * xs[i]

    run()
    return w.to_numpy(), g.to_numpy()


def _grid(dim, h, support, per_h):
    """Midpoint lattice covering [-support h, support h]^dim with spacing h/per_h; cell volume."""
    n = int(2 * support * per_h)
    ax = -support * h + (np.arange(n) + 0.5) * (2 * support * h / n)
    pts = np.stack([a.ravel() for a in np.meshgrid(*[ax] * dim, indexing="ij")], axis=1)
    return pts, (2 * support * h / n) ** dim


@pytest.mark.parametrize("name", list(KERNELS))
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_normalised(cpu64, name, dim):
    # Given a kernel in `dim` dimensions, When W is integrated by the midpoint rule on a fine lattice,
    # Then the integral is 1 - (stated truncation defect of the Gaussian; 0 for the compact kernels).
    kern = make_kernel(name, dim)
    pts, dv = _grid(dim, H, kern.support, {1: 400, 2: 40, 3: 14}[dim])
    w, _ = _eval(kern, pts, H)
    integral = w.sum() * dv
    # midpoint-rule error: smooth kernels converge as (dx/h)^2 ~ 1e-4 on the 3D lattice; the Gaussian's
    # cut at 3h is a jump of e^-9 sigma, whose cell-boundary error is smaller still
    tol = {1: 1e-6, 2: 1e-4, 3: 2e-3}[dim]
    assert abs(integral - (1.0 - kern.mass_defect)) < tol


@pytest.mark.parametrize("name", list(KERNELS))
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_gradient_odd_compact_and_consistent(cpu64, name, dim):
    # Given random points inside and outside the support,
    kern = make_kernel(name, dim)
    rng = np.random.default_rng(dim)
    r = rng.uniform(0.01, 1.3 * kern.support, 400) * H
    dirs = rng.normal(size=(400, dim))
    pts = dirs / np.linalg.norm(dirs, axis=1, keepdims=True) * r[:, None]
    w, g = _eval(kern, pts, H)
    w_m, g_m = _eval(kern, -pts, H)
    # Then grad W is odd and W even (exactly: both are functions of r^2 times x),
    assert np.array_equal(g, -g_m) and np.array_equal(w, w_m)
    # W and grad W vanish at and beyond the support,
    out = r >= kern.support * H
    assert np.all(w[out] == 0.0) and np.all(g[out] == 0.0)
    # and grad W equals dW/dr x/r (central difference in r; relative error O(eps^2) ~ 1e-8, 1e-6 allowed),
    # outside the core of a kernel whose gradient is held at its peak inside q_c (Thomas & Couchman 1992)
    core = getattr(kern, "core_q", 0.0) * H
    inside = (r < kern.support * H * 0.98) & (r > core * 1.001)
    eps = 1e-5 * H
    unit = pts / r[:, None]
    w_p, _ = _eval(kern, unit * (r + eps)[:, None], H)
    w_n, _ = _eval(kern, unit * (r - eps)[:, None], H)
    dwdr = (w_p - w_n) / (2 * eps)
    radial = (g * unit).sum(axis=1)
    scale = np.abs(dwdr[inside]).max()
    assert np.allclose(radial[inside], dwdr[inside], atol=1e-6 * scale, rtol=0)
    # grad W points towards the centre (W' <= 0)
    assert np.all(radial <= 0.0)
    if core:
        # and inside the core |grad W| is its value at q_c, the kernel's steepest slope (to round-off)
        at_c, _ = _eval(kern, np.vstack([unit[:1] * (core + eps), unit[:1] * (core - eps)]), H)
        peak = abs(at_c[0] - at_c[1]) / (2 * eps)
        held = r < core * 0.999
        assert held.sum() > 10
        assert np.allclose(-radial[held], peak, rtol=1e-6, atol=0)
        assert np.all(-radial <= peak * (1 + 1e-6))


def test_lattice_partition_of_unity(cpu64):
    # Given a 2D square lattice of spacing dx and h = 1.3 dx, When sum_j V_j W_ij is formed at a node,
    # Then it is 1 up to the kernel's discretisation error (Gaussian at h/dx = 1.3: < 1e-3 plus truncation).
    kern = make_kernel("gaussian", 2)
    dx, h = 1.0, 1.3
    ax = np.arange(-6, 7) * dx
    pts = np.stack([a.ravel() for a in np.meshgrid(ax, ax, indexing="ij")], axis=1).astype(float)
    w, _ = _eval(kern, pts, h)
    assert abs(w.sum() * dx * dx - 1.0) < 1e-3 + kern.mass_defect


def test_unknown_kernel_is_a_clear_error():
    from tisph.errors import ConfigError
    with pytest.raises(ConfigError, match="unknown kernel 'gauss'.*gaussian"):
        make_kernel("gauss", 2)




@pytest.mark.parametrize("name", list(KERNELS))
def test_gradient_factor_from_the_callers_inverse_distance(cpu64, name):
    # Given the force pass's form f_inv_r(r2, 1/r, h) (it holds 1/r already), Then it is f(r2, h) to round-off
    kern = make_kernel(name, 2)
    r = np.random.default_rng(5).uniform(0.01, 1.1 * kern.support, 300) * H
    a, b = ti.field(float, shape=len(r)), ti.field(float, shape=len(r))
    rs = ti.field(float, shape=len(r))
    rs.from_numpy(r)

    @ti.kernel
    def run():
        for i in range(len(r)):
            a[i] = kern.f(rs[i] * rs[i], H)
            b[i] = kern.f_inv_r(rs[i] * rs[i], 1.0 / rs[i], H)

    run()
    fa, fb = a.to_numpy(), b.to_numpy()
    assert np.allclose(fa, fb, rtol=1e-12, atol=1e-14 * np.abs(fa).max())
