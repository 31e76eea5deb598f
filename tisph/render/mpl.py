"""matplotlib contour frames (the default renderer) and the paper-style figures, drawn headless with Agg.

With render/charts.py (the studies' charts) the only tisph modules that import matplotlib (docs/design.md
rule 11). It uses `Figure` + `FigureCanvasAgg` directly, never pyplot, so it changes no global backend and
keeps no figure registry.

Every frame of an `MplContourRenderer` has the same pixel size, a multiple of 16 in both directions (even
for yuv420p, and equal to the macro block that video.Mp4Writer uses, so nothing is rescaled), and the same
layout: axes spanning exactly the box (walls = picture edges), equal aspect, colour bar at the right.
"""
import warnings

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..errors import TisphError

_BLOCK = 16  # frame sizes are multiples of this (video.py's macro_block_size)
# contourpy's "serial" algorithm (its newer one) traces the same level sets as matplotlib's default "mpl2014"
# in about half the time of a frame's render() (benchmarks/NOTES.md, fourteenth session); the frames differ in
# ~1e-5 of their pixels, by one colour level (how a saddle cell's polygons are joined)
CONTOUR_ALGORITHM = "serial"


def round_up_block(n, k=_BLOCK):
    return int(-(-int(n) // k) * k)


def _fill_box(image, box_lo, box_hi):
    """Pixel-centre coordinates extended to the box edges (values repeated from the edge pixels), so that
    filled contours cover the axes exactly from wall to wall. Returns (xs, ys, padded image)."""
    ny, nx = image.shape
    dx = (box_hi[0] - box_lo[0]) / nx
    dy = (box_hi[1] - box_lo[1]) / ny
    xs = np.concatenate([[box_lo[0]], box_lo[0] + (np.arange(nx) + 0.5) * dx, [box_hi[0]]])
    ys = np.concatenate([[box_lo[1]], box_lo[1] + (np.arange(ny) + 0.5) * dy, [box_hi[1]]])
    return xs, ys, np.pad(np.asarray(image, float), 1, mode="edge")


def contour_levels(levels, vmin, vmax):
    """Filled-contour levels. A flat range (vmin == vmax, e.g. limits taken from a uniform field) is widened
    by 0.1 % so the frame still draws; reversed or non-finite limits are an error."""
    if vmin is None or vmax is None or not np.isfinite([vmin, vmax]).all() or vmax < vmin:
        raise TisphError(f"contour colour limits need finite vmin <= vmax, got vmin={vmin}, vmax={vmax}")
    if vmax == vmin:
        pad = max(1e-3 * abs(vmin), 1e-12)
        vmin, vmax = vmin - pad, vmax + pad
    if np.isscalar(levels):
        return np.linspace(vmin, vmax, int(levels) + 1)
    return np.asarray(levels, float)


def _contours(ax, image, box_lo, box_hi, levels, cmap, lines, drawn=None):
    """Filled contours (values past the limits take the end colours) and thin contour lines. `drawn`, if
    given, is a list that receives the artists (so that a frame renderer can remove them for the next frame)."""
    xs, ys, img = _fill_box(image, box_lo, box_hi)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no contour levels were found" for a flat field is not an error
        cs = ax.contourf(xs, ys, img, levels=levels, cmap=cmap, extend="both", algorithm=CONTOUR_ALGORITHM)
        artists = [cs]
        if lines and len(levels) > 2:
            artists.append(ax.contour(xs, ys, img, levels=levels[1:-1], colors="k", linewidths=0.4, alpha=0.6,
                                      algorithm=CONTOUR_ALGORITHM))
    ax.set_xlim(box_lo[0], box_hi[0])
    ax.set_ylim(box_lo[1], box_hi[1])
    ax.set_aspect("equal")
    if drawn is not None:
        drawn.extend(artists)
    return cs


class MplContourRenderer:
    """Contour frames of a 2D field: contourf + contour lines, fixed colour limits, colour bar, title.

    res = (width, height) of the frame in pixels, each rounded up to a multiple of 16. levels: the number
    of filled bands between vmin and vmax, or explicit level values. The axes keep the box's aspect ratio
    and are centred in the space left of the colour bar.
    """

    def __init__(self, box_lo=(0.0, 0.0), box_hi=(1.0, 1.0), res=(640, 512), levels=20, cmap="viridis", *,
                 dpi=100, lines=True, blit=True):
        self.box_lo = np.asarray(box_lo, float).reshape(2)
        self.box_hi = np.asarray(box_hi, float).reshape(2)
        self.frame_size = (round_up_block(res[0]), round_up_block(res[1]))   # (W, H) in pixels
        self.levels, self.cmap, self.lines, self.dpi = levels, cmap, bool(lines), dpi
        w, h = self.frame_size
        self.fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        self.ax, self.cax = self._layout(w, h)
        # what stays from frame to frame while the levels and the label do: axes, ticks, colour bar, title;
        # a frame then only replaces its contour sets (2x faster than clearing: the ticks are rebuilt on a
        # clear, ~55 ms of a 110 ms frame); the pixels are the same either way (tests/test_render.py)
        self._kept, self._drawn, self._title = None, [], None
        # blit: the pixels of that kept layout (everything but the contour sets, the spines drawn over them and
        # the title) are rendered once; a frame restores them and draws only its own artists, in the order a
        # full draw does (ticks, labels and colour bar cost ~28 ms of a ~68 ms full draw). blit=False redraws
        # the whole figure every frame: the same pixels (tests/test_render.py), the reference.
        self.blit, self._background = bool(blit), None

    def _layout(self, w, h):
        """Fixed axes rectangles (figure fractions), identical for every frame."""
        left, right, bottom, top = 0.09 * w, 0.80 * w, 0.08 * h, 0.90 * h   # pixels available to the axes
        ext = self.box_hi - self.box_lo
        scale = min((right - left) / ext[0], (top - bottom) / ext[1])
        aw, ah = ext[0] * scale, ext[1] * scale
        x0, y0 = left + 0.5 * (right - left - aw), bottom + 0.5 * (top - bottom - ah)
        ax = self.fig.add_axes([x0 / w, y0 / h, aw / w, ah / h])
        cax = self.fig.add_axes([(x0 + aw + 0.03 * w) / w, y0 / h, 0.03, ah / h])
        return ax, cax

    def render(self, image2d, *, title="", vmin, vmax, label=""):
        """The frame for `image2d` ((ny, nx), row 0 at box_lo[1]) as an (H, W, 3) uint8 array."""
        image = np.asarray(image2d, float)
        if image.ndim != 2:
            raise TisphError(f"the contour renderer needs a 2D image, got shape {image.shape}")
        levels = contour_levels(self.levels, vmin, vmax)
        kept = (tuple(levels), label)
        fresh = kept != self._kept
        if fresh:  # new levels or label: a new layout
            self.ax.clear()
            self.cax.clear()
        else:      # the same layout: only the contour sets go
            for artist in self._drawn:
                artist.remove()
        self._drawn = []
        cs = _contours(self.ax, image, self.box_lo, self.box_hi, levels, self.cmap, self.lines, self._drawn)
        if fresh:
            self.fig.colorbar(cs, cax=self.cax, label=label)
            self._title = self.ax.set_title(title, fontsize=10)
            self._kept = kept
            self._background = self._layout_pixels() if self.blit else None
        else:
            self._title.set_text(title)
        if self._background is None:
            self.canvas.draw()
        else:
            self.canvas.restore_region(self._background)
            for artist in self._own_artists():
                self.ax.draw_artist(artist)
        rgb = np.asarray(self.canvas.buffer_rgba())[..., :3].copy()
        w, h = self.frame_size
        if rgb.shape != (h, w, 3):  # guards the fixed-size promise the MP4 writer relies on
            raise TisphError(f"matplotlib drew a {rgb.shape[1]}x{rgb.shape[0]} frame instead of {w}x{h}")
        return rgb

    def _own_artists(self):
        """What a frame draws over the kept layout, in a full draw's order (by zorder): the filled contours
        (1), the contour lines (2), the spines (2.5: over the contours, at the walls), the title (3)."""
        return [*self._drawn, *self.ax.spines.values(), self._title]

    def _layout_pixels(self):
        """The kept layout rendered once without the frame's own artists: the region each frame restores.
        A full draw first places the title (Axes.draw sets its height, differently while it is hidden)."""
        self.canvas.draw()
        placed = self._title.get_position()
        own = self._own_artists()
        for artist in own:
            artist.set_visible(False)
        try:
            self.canvas.draw()
            return self.canvas.copy_from_bbox(self.fig.bbox)
        finally:
            for artist in own:
                artist.set_visible(True)
            self._title.set_position(placed)


def contour_colours(cmap, levels):
    """(len(levels) + 1, 3) RGB in 0..1: [under, band 0, ..., band n-1, over], as matplotlib's contourf with
    extend="both" colours them (ContourSet._process_colors: map(norm(mid-level)), norm from the first to the
    last level). Used by the tiui renderer, once per renderer, so that it needs no matplotlib per frame."""
    import matplotlib
    cm = matplotlib.colormaps[cmap] if isinstance(cmap, str) else cmap
    lv = np.asarray(levels, float)
    mids = (0.5 * (lv[:-1] + lv[1:]) - lv[0]) / (lv[-1] - lv[0])
    rgba = np.vstack([cm.get_under(), cm(mids), cm.get_over()])
    return np.asarray(rgba[:, :3], float)


def _save(fig, path, dpi):
    FigureCanvasAgg(fig)
    fig.savefig(str(path), dpi=dpi)
    return path


def _panel_grid(rows, cols, panel_wh, *, left, right, bottom, top, gap_w, gap_h):
    """A figure of rows x cols axes of panel_wh inches each, at fixed margins and gaps (inches). Placed once,
    instead of by the constrained layout engine, which measures every tick label of every panel at the save
    (~0.4 s of a 1 s figure of 3 x 3 panels). Returns (figure, (rows, cols) axes, (w, h) in inches)."""
    pw, ph = panel_wh
    w = left + cols * pw + (cols - 1) * gap_w + right
    h = bottom + rows * ph + (rows - 1) * gap_h + top
    fig = Figure(figsize=(w, h))
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True, sharey=True,
                        gridspec_kw=dict(left=left / w, right=1.0 - right / w, bottom=bottom / h, top=1.0 - top / h,
                                         wspace=gap_w / pw, hspace=gap_h / ph))
    return fig, axes, (w, h)


def panel_figure(images, path, field_name, vmin, vmax, *, box_lo=(0.0, 0.0), box_hi=(1.0, 1.0), levels=20,
                 cmap="viridis", panel_inches=3.0, dpi=150):
    """Side-by-side contour panels saved as PNG: methods as rows, times as columns, one colour bar.

    images: {(method, time): (ny, nx) array}. Methods keep their first-seen order, times are sorted; a
    missing (method, time) (e.g. a run that failed earlier) is drawn as an empty panel marked "no data"."""
    methods = list(dict.fromkeys(k[0] for k in images))
    times = sorted({k[1] for k in images})
    lv = contour_levels(levels, vmin, vmax)
    box_lo, box_hi = np.asarray(box_lo, float), np.asarray(box_hi, float)
    aspect = (box_hi[1] - box_lo[1]) / (box_hi[0] - box_lo[0])
    # margins (inches): tick labels left and below, a panel title above each row, the colour bar at the right
    margin = dict(left=0.55, right=1.05, bottom=0.4, top=0.3)
    fig, axes, (w, h) = _panel_grid(len(methods), len(times), (panel_inches, panel_inches * aspect),
                                    gap_w=0.45, gap_h=0.3, **margin)
    cs = None
    for r, method in enumerate(methods):
        for c, t in enumerate(times):
            ax = axes[r, c]
            if (method, t) in images:
                cs = _contours(ax, images[(method, t)], box_lo, box_hi, lv, cmap, True)
            else:
                ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
                ax.set_xlim(box_lo[0], box_hi[0])
                ax.set_ylim(box_lo[1], box_hi[1])
                ax.set_aspect("equal")
            ax.set_title(f"{method}, t = {t:g}", fontsize=9)
    if cs is not None:
        # 0.2 in right of the panels, 0.15 in wide, as tall as the panel block
        bar_left = w - margin["right"] + 0.2
        cax = fig.add_axes([bar_left / w, margin["bottom"] / h, 0.15 / w, 1.0 - (margin["bottom"] + margin["top"]) / h])
        fig.colorbar(cs, cax=cax, label=field_name)
    return _save(fig, path, dpi)


def profile_figure(curves, path, ylabel, *, xlabel="s", exact=None, dpi=150, panel_inches=(4.0, 3.0)):
    """Line profiles saved as PNG: one panel per time, one line per method.

    curves: {(method, time): (s, q)} with s the position along the profile line. exact: optional
    {time: (s, q)} drawn as a black reference line in the matching panel."""
    methods = list(dict.fromkeys(k[0] for k in curves))
    times = sorted({k[1] for k in curves} | set(exact or {}))
    # the same size as before, at fixed margins (inches) for the axis labels and the panel titles
    pw, ph = panel_inches
    fig, axes, _ = _panel_grid(1, len(times), (pw - 0.25, ph - 0.85), left=0.75, right=0.1, bottom=0.5,
                               top=0.25, gap_w=0.15, gap_h=0.0)
    axes = axes[0]
    for ax, t in zip(axes, times):
        if exact and t in exact:
            ax.plot(*exact[t], color="k", lw=1.0, zorder=3, label="exact")
        for i, method in enumerate(methods):   # one colour per method in every panel
            if (method, t) in curves:
                s, q = curves[(method, t)]
                ax.plot(s, q, color=f"C{i}", lw=1.0, marker=".", ms=2, label=method)
        ax.set_title(f"t = {t:g}", fontsize=9)
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(ylabel)
    axes[0].legend(fontsize=8)
    return _save(fig, path, dpi)


def tube_figure(curves, path, title, ylabel, *, exact=None, xlabel="x", dpi=120):
    """A 1D profile saved as PNG (the paper's figs. 1-3): each method's particles as open markers, the exact
    solution as a black line. curves: [(method, x, q)]; exact: (x, q) or None."""
    fig = Figure(figsize=(7, 4.5), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    if exact is not None:
        ax.plot(*exact, "k-", lw=1.2, label="exact")
    for (method, x, q), marker in zip(curves, "os^dv<>"):
        ax.plot(x, q, marker, ms=2.2, mfc="none", lw=0, label=method)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(frameon=False)
    fig.tight_layout()
    return _save(fig, path, dpi)


def radial_profile_figure(panels, path, title, *, xlabel="r", dpi=130, panel_inches=(4.2, 3.3)):
    """Radial profiles saved as PNG: one panel per field, one line per method, the exact profile in black.

    panels: [(ylabel, exact, curves)] with exact (r, q) or None and curves {label: (r, q)} (NaN gaps allowed:
    shells without particles)."""
    fig = Figure(figsize=(panel_inches[0] * len(panels), panel_inches[1]), layout="constrained")
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, (ylabel, exact, curves) in zip(axes, panels):
        if exact is not None:
            ax.plot(*exact, color="k", lw=1.2, zorder=3, label="exact")
        for i, (label, (r, q)) in enumerate(curves.items()):
            ax.plot(r, q, color=f"C{i}", lw=1.0, marker=".", ms=2.5, label=label)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    return _save(fig, path, dpi)
