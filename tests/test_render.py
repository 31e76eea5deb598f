"""Rendering and video: SPH interpolation onto pixels (sarracen's single-particle test), the contour frames and
the MP4 writer (docs/design.md §3.4, "render, video")."""
import math
import subprocess
import sys

import numpy as np
import pytest

from tisph.errors import ConfigError, TisphError
from tisph.lattice import cell_centred

BOX_LO, BOX_HI, RES = (0.0, 0.0), (1.0, 0.8), (80, 64)   # square pixels of 0.0125


# ---------------------------------------------------------------- NumPy reference kernels (2D)
def _w_ref(name, r2, h):
    q = np.sqrt(r2) / h
    if name == "gaussian":
        return np.where(q < 3.0, np.exp(-q * q) / (math.pi * h * h), 0.0)
    if name == "cubic":
        t = np.maximum(2.0 - q, 0.0)
        return 10.0 / (7.0 * math.pi * h * h) * np.where(q < 1.0, 1 - 1.5 * q * q + 0.75 * q ** 3, 0.25 * t ** 3)
    if name == "wendland2":
        t = np.maximum(1.0 - 0.5 * q, 0.0)
        return 7.0 / (4.0 * math.pi * h * h) * t ** 4 * (2.0 * q + 1.0)
    raise KeyError(name)


def _brute_force(fi, x, vol, h, q):
    X, Y = fi.pixel_centres()
    r2 = (X[..., None] - x[:, 0]) ** 2 + (Y[..., None] - x[:, 1]) ** 2
    return np.sum(vol * q * _w_ref("gaussian", r2, h), axis=-1)


def _lattice(n, lo=(0.0, 0.0), hi=(1.0, 1.0)):
    """Cell centres of square cells over the box: n along x, as many of the same size as fit along y."""
    dx = (hi[0] - lo[0]) / n
    return cell_centred(lo, hi, (n, int(round((hi[1] - lo[1]) / dx))))[0], dx


@pytest.fixture(scope="module")
def interp(cpu64):
    """One Gaussian interpolator shared by the tests (each new one compiles its kernels, ~1 s)."""
    from tisph.render.grid import FieldInterpolator
    return FieldInterpolator(BOX_LO, BOX_HI, RES, "gaussian", n_max=1)


# ---------------------------------------------------------------- interpolation
@pytest.mark.parametrize("kernel", ["gaussian", "cubic", "wendland2"])
def test_single_particle_renders_as_its_kernel(cpu64, interp, kernel):
    from tisph.render.grid import FieldInterpolator
    # Given one particle off the pixel lattice, partly outside the box (its support crosses x = 0)
    fi = interp if kernel == "gaussian" else FieldInterpolator(BOX_LO, BOX_HI, RES, kernel, n_max=1)
    x, m, rho, h, q = np.array([[0.0713, 0.4521]]), 2.0, 4.0, 0.09, 3.0
    # When it is rendered
    img = fi.interpolate(x, m, rho, h, q)
    # Then every pixel is (m/rho) q W(|x_p - x|, h) at the pixel centre, and exactly 0 beyond the support
    X, Y = fi.pixel_centres()
    ref = (m / rho) * q * _w_ref(kernel, (X - x[0, 0]) ** 2 + (Y - x[0, 1]) ** 2, h)
    assert img.shape == (RES[1], RES[0])
    assert np.count_nonzero(ref) > 100
    # rtol 1e-12: f64 with the kernel's polynomial exp (2e-16) leaves ~1e-15; atol 1e-14 x peak covers the
    # pixels at the compact supports' edge, where W ~ (2 - q)^3 and the rounding of q dominates
    np.testing.assert_allclose(img, ref, rtol=1e-12, atol=1e-14 * ref.max())
    assert np.all(img[ref == 0.0] == 0.0)


def test_random_particles_match_brute_force_as_n_changes(cpu64, interp):
    # Given random particles with smoothing lengths varying 3x (cells sized by the largest support)
    rng = np.random.default_rng(7)
    for n in (200, 1500, 37):  # grows past the capacity (reallocation), then shrinks (reuse)
        x = rng.uniform(-0.05, 1.05, (n, 2)) * np.array([1.0, 0.8])
        m, rho = rng.uniform(0.5, 1.5, n), rng.uniform(0.8, 1.2, n)
        h, q = rng.uniform(0.02, 0.06, n), rng.normal(size=n)
        # When they are rendered
        img = interp.interpolate(x, m, rho, h, q)
        # Then the cell-grid gather equals the all-pairs sum over every particle (to summation-order
        # rounding: ~30 terms of either sign per pixel, 1e-12 of the largest value is generous)
        ref = _brute_force(interp, x, m / rho, h, q)
        np.testing.assert_allclose(img, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    assert interp.capacity >= 1500


def test_uniform_lattice_renders_constant_interior(cpu64, interp):
    # Given a uniform field q on a square lattice (spacing dx, m/rho = dx^2) filling the box, h = 1.5 dx
    x, dx = _lattice(40, BOX_LO, BOX_HI)
    h, q = 1.5 * dx, 3.7
    # When it is rendered without normalisation
    img = interp.interpolate(x, 2.0 * dx * dx, 2.0, h, q)
    # Then pixels farther than the support 3h from every wall show q times the lattice's partition of unity
    # sum_j dx^2 W(x - x_j, h) = 1 - e^-9 (the mass cut off at 3h, eq. 4 of the paper, not renormalised)
    # up to (i) the lattice-sum error of that discontinuous cut, a fraction of the cut tail e^-9 (measured
    # 4.5e-5), and (ii) Poisson-summation aliasing 4 exp(-pi^2 (h/dx)^2) = 9e-10: bound e^-9 in all.
    X, Y = interp.pixel_centres()
    inner = (X > 3 * h) & (X < BOX_HI[0] - 3 * h) & (Y > 3 * h) & (Y < BOX_HI[1] - 3 * h)
    assert inner.sum() > 1000
    defect = math.exp(-9.0)
    assert np.max(np.abs(img[inner] / q - (1.0 - defect))) < defect + 4 * math.exp(-math.pi ** 2 * 2.25)
    # ... while at the walls the sum is deficient (half the kernel is missing), which normalise=True fixes
    assert img[0, RES[0] // 2] / q < 0.75 and img[0, 0] / q < 0.5


def test_normalise_gives_exact_uniform_field_at_edges(cpu64, interp):
    # Given a uniform q on jittered particles with random m/rho and h, filling only the left half of the box
    rng = np.random.default_rng(3)
    x, dx = _lattice(40, BOX_LO, (0.5, BOX_HI[1]))
    x = x + rng.uniform(-0.3, 0.3, x.shape) * dx
    n = len(x)
    h = rng.uniform(1.2, 1.8, n) * dx
    q = 1.234
    # When it is rendered with normalise=True (empty pixels marked NaN)
    img = interp.interpolate(x, rng.uniform(0.5, 1.5, n) * dx * dx, rng.uniform(0.8, 1.2, n), h, q,
                             normalise=True, empty=np.nan)
    # Then every reached pixel, walls and the edge of the empty region included, is q: the two sums share
    # their terms, so only their rounding differs (1e-12 relative, ~100 positive terms per pixel)
    X, _ = interp.pixel_centres()
    reached = np.isfinite(img)
    assert reached[X < 0.5].all()
    np.testing.assert_allclose(img[reached], q, rtol=1e-12)
    # and pixels beyond every particle's support get `empty`
    assert not reached[X > x[:, 0].max() + 3.0 * h.max()].any()


def test_two_fields_in_one_gather_equal_two_separate_ones(cpu64, interp):
    from tisph.render.grid import FieldInterpolator
    # Given random particles and two fields (the frames' pressure and density), and an interpolator for two
    rng = np.random.default_rng(11)
    n = 800
    x = rng.uniform(0.0, 1.0, (n, 2)) * np.array([1.0, 0.8])
    m, rho, h = rng.uniform(0.5, 1.5, n), rng.uniform(0.8, 1.2, n), rng.uniform(0.02, 0.06, n)
    p, q = rng.uniform(0.1, 2.0, n), rng.normal(size=n)
    # (made small, so that it grows while the module's other interpolator exists: that growth segfaulted when
    # it destroyed its old fields)
    two = FieldInterpolator(BOX_LO, BOX_HI, RES, "gaussian", n_max=1, fields=2)
    # When both are rendered in one call, and each alone by the one-field interpolator
    both = two.interpolate_fields(x, m, rho, h, [p, q], normalise=True)
    alone = [interp.interpolate(x, m, rho, h, f, normalise=True) for f in (p, q)]
    # Then the images agree to summation rounding: the same terms, but fast-math may vectorise and reassociate
    # the two-field accumulation differently (~30 terms of either sign a pixel: 1e-12 of the largest value, as
    # against the brute force above; measured 5e-14 where q's terms cancel)
    for b, a in zip(both, alone):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * np.abs(a).max())
    # and asking for more fields than it holds is an error
    with pytest.raises(TisphError, match="1 to 2 fields"):
        two.interpolate_fields(x, m, rho, h, [p, q, p])


# ---------------------------------------------------------------- renderers
def test_mpl_frames_have_a_fixed_even_size(cpu64):
    from tisph.render import make_renderer
    # Given a contour renderer for a non-square box with a requested size that is not a multiple of 16
    r = make_renderer("mpl", box_lo=(0.0, 0.0), box_hi=(0.6, 0.3), res=(500, 390), levels=12)
    X, Y = np.meshgrid(np.linspace(0, 1, 60), np.linspace(0, 1, 30))
    fields = [np.sin(4 * X) * Y, np.full_like(X, 0.2), np.where(X > 0.5, np.nan, 5.0 * X)]  # flat, NaN, past vmax
    # When different fields and titles are drawn
    frames = [r.render(f, title=f"t = {k * 0.1:.2f}  method {'x' * k}", vmin=-1.0, vmax=1.0, label="p")
              for k, f in enumerate(fields)]
    # Then every frame is uint8 RGB of the same size, a multiple of 16 (even, for yuv420p)
    assert r.frame_size == (512, 400)
    for f in frames:
        assert f.dtype == np.uint8 and f.shape == (400, 512, 3)
    assert not np.array_equal(frames[0], frames[1])
    # and limits taken from a flat field (vmin == vmax) still draw, while reversed limits are an error
    assert r.render(fields[1], vmin=0.2, vmax=0.2).shape == (400, 512, 3)
    with pytest.raises(TisphError, match="vmin <= vmax"):
        r.render(fields[0], vmin=1.0, vmax=-1.0)


def test_a_kept_frame_layout_draws_the_same_pixels_as_a_fresh_one(cpu64):
    from tisph.render import make_renderer
    # Given two contour frames drawn one after the other by one renderer (it keeps its axes, ticks and colour
    # bar while the levels and label stay: only the contour sets are replaced, drawn over the kept layout's
    # pixels),
    X, Y = np.meshgrid(np.linspace(0, 1, 64), np.linspace(0, 1, 64))
    fields = [np.sin(4 * X) * Y, np.cos(3 * Y) * X + 0.1]
    kept = make_renderer("mpl", box_lo=(0.0, 0.0), box_hi=(0.3, 0.3), res=(320, 280))
    seq = [kept.render(f, title=f"riemann: pressure, t = {0.02 * k:.3f}", vmin=-1.0, vmax=1.0, label="pressure")
           for k, f in enumerate(fields)]
    # Then each equals, pixel for pixel, the same frame drawn by a fresh renderer that draws the whole figure,
    for k, f in enumerate(fields):
        fresh = make_renderer("mpl", box_lo=(0.0, 0.0), box_hi=(0.3, 0.3), res=(320, 280), blit=False)
        one = fresh.render(f, title=f"riemann: pressure, t = {0.02 * k:.3f}", vmin=-1.0, vmax=1.0,
                           label="pressure")
        assert np.array_equal(seq[k], one), k
    # and new limits after kept frames redraw the layout with the new colour bar (the frame differs from the
    # same field and title under the kept limits)
    before = kept.render(fields[1], title="t", vmin=-1.0, vmax=1.0, label="pressure")
    other = kept.render(fields[1], title="t", vmin=-2.0, vmax=2.0, label="pressure")
    assert other.shape == before.shape and not np.array_equal(other, before)


def test_renderer_registry(cpu64):
    from tisph.render import RENDERERS, make_renderer
    # Given the registry; When an unknown name is asked for; Then ConfigError names the known ones
    with pytest.raises(ConfigError, match="unknown renderer 'nope'.*mpl.*none"):
        make_renderer("nope")
    # and "none" draws nothing
    assert {"mpl", "none"} <= set(RENDERERS)
    assert make_renderer("none").render(np.zeros((4, 4)), vmin=0, vmax=1) is None


def test_importing_render_and_video_loads_no_matplotlib():
    # Given a fresh interpreter; When the render package, grid and video are imported; Then matplotlib is
    # not loaded (it belongs to render/mpl.py and render/charts.py only) and no Taichi runtime has started
    code = ("import sys, tisph.render, tisph.render.grid, tisph.output.video, taichi as ti; "
            "assert 'matplotlib' not in sys.modules; assert ti.lang.impl.get_runtime().prog is None")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)


def test_paper_figures_are_written(tmp_path):
    from tisph.render.mpl import panel_figure, profile_figure, tube_figure
    import imageio.v2 as iio
    # Given images for 2 methods x 3 times (one missing, as after a failed run) and profiles
    img = np.outer(np.linspace(0, 1, 20), np.ones(20))
    images = {(m, t): img * t for m in ("classic", "riemann") for t in (0.5, 1.0, 2.0)}
    del images[("classic", 2.0)]
    s = np.linspace(0, 1, 30)
    curves = {(m, t): (s, s * t) for m in ("classic", "riemann") for t in (0.5, 1.0)}
    # When the figures are saved; Then they are PNGs, the panel grid wider than tall (3 columns, 2 rows)
    p1 = panel_figure(images, tmp_path / "panel.png", "p", 0.0, 2.0)
    p2 = profile_figure(curves, tmp_path / "profile.png", "p", exact={1.0: (s, s)})
    a, b = iio.imread(p1), iio.imread(p2)
    assert a.shape[1] > a.shape[0] and b.ndim == 3
    # and a 1D tube figure (particles of two methods, the exact line) is a 7 x 4.5 inch PNG at 120 dpi
    c = iio.imread(tube_figure([("classic", s, s), ("riemann", s, s * s)], tmp_path / "tube.png", "t = 0.2", "p",
                               exact=(s, s)))
    assert c.shape[:2] == (540, 840)


# ---------------------------------------------------------------- video
def _frames(k, size=(400, 512)):
    rng = np.random.default_rng(0)
    return [rng.integers(0, 256, (*size, 3), dtype=np.uint8) for _ in range(k)]


def test_mp4_decodes_to_k_frames_of_the_size(tmp_path):
    from tisph.output.video import Mp4Writer, probe
    # Given K frames of a fixed size; When they are written
    path = tmp_path / "a.mp4"
    with Mp4Writer(path, fps=10) as mp4:
        for f in _frames(7):
            mp4.append(f)
    # Then a full decode counts K frames of that (W, H)
    assert probe(path) == (7, (512, 400))


def test_mp4_writer_keeps_a_valid_file_when_the_run_fails(tmp_path):
    from tisph.output.video import Mp4Writer, probe
    # Given a writer that received 3 frames; When the code inside `with` raises
    path = tmp_path / "partial.mp4"
    with pytest.raises(RuntimeError, match="solver blew up"):
        with Mp4Writer(path) as mp4:
            for f in _frames(3, (64, 96)):
                mp4.append(f)
            raise RuntimeError("solver blew up")
    # Then the original error propagates, close() stays idempotent, and the file holds the 3 frames
    mp4.close()
    assert probe(path) == (3, (96, 64))


def test_mp4_writer_fails_loudly_when_ffmpeg_fails(tmp_path):
    from tisph.output.video import Mp4Writer
    import os
    if not os.path.exists("/dev/full"):
        pytest.skip("needs /dev/full to simulate a full disk")
    # Given an .mp4 path whose writes fail with ENOSPC (a link to /dev/full), i.e. a full disk
    path = tmp_path / "full.mp4"
    path.symlink_to("/dev/full")
    # When frames are written; Then a TisphError names the file (ffmpeg's own reason goes to stderr)
    with pytest.raises(TisphError, match="full.mp4"):
        with Mp4Writer(path) as mp4:
            for f in _frames(60, (64, 64)):
                mp4.append(f)
    # and a writer for a missing directory fails before any frame
    with pytest.raises(TisphError, match="does not exist"):
        Mp4Writer(tmp_path / "missing" / "x.mp4")
