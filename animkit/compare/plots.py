"""PNG plots for the comparison reports: line plots, bar charts, heatmaps and filmstrips.

Plots use matplotlib (Agg backend) when it is importable and otherwise a small Pillow
ImageDraw plotter with the same elements: framed axes, "nice" ticks (1-2-5 steps, powers of
ten on log axes), axis labels with units, a title and a legend.  Filmstrips are image
composition and always use Pillow.  Every function writes one PNG and returns its path.
"""

from __future__ import annotations

import math
import os

import numpy as np
from PIL import Image, ImageDraw, ImageFont

try:  # optional: nicer plots where it is installed
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    plt = None

__all__ = ["line_plot", "bar_plot", "heatmap", "filmstrip", "nice_ticks", "HAVE_MATPLOTLIB"]

#: Whether the plots are drawn with matplotlib.
HAVE_MATPLOTLIB = plt is not None

# matplotlib's tab10, so both back ends colour the methods alike.
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
           "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")
_DPI = 100


def _font(size):
    return ImageFont.load_default(size=size)


def nice_ticks(lo: float, hi: float, n: int = 6) -> np.ndarray:
    """About ``n`` tick positions with a 1, 2 or 5 times a power of ten step covering [lo, hi].

    Parameters
    ----------
    lo, hi : float
        Data range (``lo == hi`` is widened by one unit, or by 1 at 0).
    n : int
        Wanted number of intervals.

    Returns
    -------
    ndarray, shape (m,)
        Ticks ``k * step`` from ``floor(lo / step)`` to ``ceil(hi / step)``.
    """
    if hi <= lo:
        pad = abs(lo) * 0.5 or 1.0
        lo, hi = lo - pad, hi + pad
    raw = (hi - lo) / max(1, n)
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 5, 10) if m * mag >= raw * (1 - 1e-9))
    k0, k1 = math.floor(lo / step + 1e-9), math.ceil(hi / step - 1e-9)
    return np.arange(k0, k1 + 1) * step


def _log_ticks(lo: float, hi: float) -> np.ndarray:
    """Powers of ten covering [lo, hi], every k-th decade so that at most 12 are labelled."""
    a, b = math.floor(math.log10(lo)), math.ceil(math.log10(hi))
    k = max(1, -(-(b - a) // 11))
    return 10.0 ** np.arange(a - (a % k), b + k, k)


def _fmt(v: float) -> str:
    if v == 0:
        return "0"
    if abs(v) >= 1e4 or abs(v) < 1e-3:
        return f"{v:.0e}".replace("e+0", "e").replace("e-0", "e-")
    return f"{v:.6g}"


def _finite(values):
    a = np.asarray(values, dtype=np.float64).ravel()
    return a[np.isfinite(a)]


class _Axes:
    """Pillow axes: data-to-pixel mapping, frame, ticks, labels, legend."""

    def __init__(self, size, title, xlabel, ylabel, xlim, ylim, logx=False, logy=False):
        self.w, self.h = size
        self.img = Image.new("RGB", size, "white")
        self.draw = ImageDraw.Draw(self.img)
        self.left, self.right, self.top, self.bottom = 78, self.w - 16, 34, self.h - 52
        self.logx, self.logy = logx, logy
        self.xticks = _log_ticks(*xlim) if logx else nice_ticks(*xlim)
        self.yticks = _log_ticks(*ylim) if logy else nice_ticks(*ylim)
        # The axes end on the outermost ticks (whole decades on log axes).
        self.xlim = (float(self.xticks[0]), float(self.xticks[-1]))
        self.ylim = (float(self.yticks[0]), float(self.yticks[-1]))
        self.title, self.xlabel, self.ylabel = title, xlabel, ylabel

    def _map(self, v, lim, log, a, b):
        v = np.asarray(v, dtype=np.float64)
        lo, hi = lim
        if log:
            v, lo, hi = np.log10(np.maximum(v, 1e-300)), math.log10(lo), math.log10(hi)
        return a + (v - lo) / (hi - lo) * (b - a)

    def px(self, x, y):
        return (self._map(x, self.xlim, self.logx, self.left, self.right),
                self._map(y, self.ylim, self.logy, self.bottom, self.top))

    def frame(self):
        d, small = self.draw, _font(11)
        for t in self.yticks:
            _, y = self.px(self.xlim[0], t)
            d.line([(self.left, y), (self.right, y)], fill="#e6e6e6")
            d.line([(self.left - 5, y), (self.left, y)], fill="black")
            d.text((self.left - 8, y), _fmt(t), fill="black", font=small, anchor="rm")
        for t in self.xticks:
            x, _ = self.px(t, self.ylim[0])
            d.line([(x, self.top), (x, self.bottom)], fill="#e6e6e6")
            d.line([(x, self.bottom), (x, self.bottom + 5)], fill="black")
            d.text((x, self.bottom + 8), _fmt(t), fill="black", font=small, anchor="mt")
        d.text((self.w / 2, 10), self.title, fill="black", font=_font(14), anchor="mt")
        d.text(((self.left + self.right) / 2, self.h - 8), self.xlabel, fill="black", font=_font(12), anchor="mb")
        label = Image.new("RGB", (self.bottom - self.top, 18), "white")
        ImageDraw.Draw(label).text((label.width / 2, 9), self.ylabel, fill="black", font=_font(12), anchor="mm")
        self.img.paste(label.rotate(90, expand=True), (4, self.top))

    def border(self):
        self.draw.rectangle([self.left, self.top, self.right, self.bottom], outline="black")

    def legend(self, labels, colors):
        if not labels:
            return
        font = _font(11)
        width = max(self.draw.textlength(s, font=font) for s in labels) + 34
        x0, y0 = self.right - width - 8, self.top + 8
        self.draw.rectangle([x0, y0, x0 + width, y0 + 16 * len(labels) + 6], fill="white", outline="#999999")
        for i, (s, c) in enumerate(zip(labels, colors)):
            y = y0 + 11 + 16 * i
            self.draw.line([(x0 + 6, y), (x0 + 24, y)], fill=c, width=3)
            self.draw.text((x0 + 30, y), s, fill="black", font=font, anchor="lm")

    def save(self, path):
        self.border()
        self.img.save(path)


def _limits(values, log, pad_zero=False):
    v = _finite(values)
    if log:
        v = v[v > 0]
    if v.size == 0:
        return (1e-3, 1.0) if log else (0.0, 1.0)
    lo, hi = float(v.min()), float(v.max())
    if pad_zero and not log:
        lo = min(lo, 0.0)
    if log and hi <= lo:
        lo, hi = lo / 10.0, hi * 10.0
    return lo, hi


def line_plot(path, series, *, title, xlabel, ylabel, logx=False, logy=False, size=(760, 380),
              vlines=()):
    """Line plot of several labelled series.

    Parameters
    ----------
    path : str or PathLike
        PNG to write.
    series : list of (label, x, y)
        ``x`` and ``y`` of equal length; NaN (and, on a log axis, non-positive) points are
        left out.
    title, xlabel, ylabel : str
        Labels, units included (e.g. ``"time (s)"``).
    logx, logy : bool
        Logarithmic axes.
    size : (int, int)
        Pixels.
    vlines : sequence of float
        x positions of thin dashed reference lines (key times).

    Returns
    -------
    str
        ``path``.
    """
    path = os.fspath(path)
    colors = [PALETTE[i % len(PALETTE)] for i in range(len(series))]
    if plt is not None:
        fig, ax = plt.subplots(figsize=(size[0] / _DPI, size[1] / _DPI), dpi=_DPI)
        for x in vlines:
            ax.axvline(x, color="#bbbbbb", lw=0.8, ls="--")
        for (label, x, y), c in zip(series, colors):
            ax.plot(x, y, label=label, color=c, lw=1.5)
        ax.set(title=title, xlabel=xlabel, ylabel=ylabel)
        ax.set_xscale("log" if logx else "linear")
        ax.set_yscale("log" if logy else "linear")
        ax.grid(True, color="#e6e6e6")
        if series:
            ax.legend(loc="best", fontsize=8)
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)
        return path
    xs = [x for _, x, _ in series]
    ys = [y for _, _, y in series]
    ax = _Axes(size, title, xlabel, ylabel, _limits(np.concatenate([np.ravel(x) for x in xs]) if xs else [], logx),
               _limits(np.concatenate([np.ravel(y) for y in ys]) if ys else [], logy, pad_zero=not logy),
               logx, logy)
    ax.frame()
    for v in vlines:
        x, _ = ax.px(v, ax.ylim[0])
        for y in range(ax.top, ax.bottom, 6):
            ax.draw.line([(x, y), (x, min(y + 3, ax.bottom))], fill="#bbbbbb")
    for (_, x, y), c in zip(series, colors):
        x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        ok = np.isfinite(x) & np.isfinite(y)
        if logx:
            ok &= x > 0
        if logy:
            ok &= y > 0
        px, py = ax.px(x, y)
        # Draw each run of valid points as one polyline so gaps stay gaps.
        breaks = np.flatnonzero(np.diff(ok.astype(np.int8)) != 0) + 1
        for run in np.split(np.arange(x.size), breaks):
            if run.size and ok[run[0]]:
                pts = list(zip(px[run].tolist(), py[run].tolist()))
                if len(pts) == 1:
                    ax.draw.ellipse([pts[0][0] - 2, pts[0][1] - 2, pts[0][0] + 2, pts[0][1] + 2], fill=c)
                else:
                    ax.draw.line(pts, fill=c, width=2)
    ax.legend([s[0] for s in series], colors)
    ax.save(path)
    return path


def bar_plot(path, labels, values, *, title, ylabel, logy=False, size=(560, 340)):
    """Bar chart, one bar per label.

    Parameters
    ----------
    path : str or PathLike
    labels : sequence of str
    values : sequence of float
        Bar heights (NaN bars are left out).
    title, ylabel : str
    logy : bool
    size : (int, int)

    Returns
    -------
    str
        ``path``.
    """
    path = os.fspath(path)
    values = np.asarray(values, dtype=np.float64)
    colors = [PALETTE[i % len(PALETTE)] for i in range(len(labels))]
    if plt is not None:
        fig, ax = plt.subplots(figsize=(size[0] / _DPI, size[1] / _DPI), dpi=_DPI)
        ax.bar(range(len(labels)), np.nan_to_num(values), color=colors, tick_label=list(labels))
        ax.set(title=title, ylabel=ylabel)
        ax.set_yscale("log" if logy else "linear")
        ax.grid(True, axis="y", color="#e6e6e6")
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)
        return path
    ax = _Axes(size, title, "", ylabel, (0.0, max(1.0, float(len(labels)))),
               _limits(values, logy, pad_zero=True), False, logy)
    ax.xticks = np.zeros(0)
    ax.frame()
    n = max(1, len(labels))
    slot = (ax.right - ax.left) / n
    base = ax.px(0, ax.ylim[0])[1]
    for i, (label, v, c) in enumerate(zip(labels, values, colors)):
        x0 = ax.left + slot * (i + 0.15)
        x1 = ax.left + slot * (i + 0.85)
        if np.isfinite(v) and (v > 0 or not logy):
            ax.draw.rectangle([x0, float(ax.px(0, v)[1]), x1, base], fill=c)
        ax.draw.text(((x0 + x1) / 2, ax.bottom + 8), label, fill="black", font=_font(11), anchor="mt")
    ax.save(path)
    return path


def _viridis_like(t):
    """Perceptually ordered dark-blue -> green -> yellow map, ``t`` in [0, 1] -> RGB uint8."""
    stops = np.array([[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]], float)
    pos = np.clip(t, 0.0, 1.0) * (len(stops) - 1)
    i = np.minimum(pos.astype(int), len(stops) - 2)
    f = (pos - i)[..., None]
    return (stops[i] * (1 - f) + stops[i + 1] * f).round().astype(np.uint8)


def heatmap(path, data, *, title, unit, vmax=None, scale=2):
    """A scalar image with a colour bar (NaN pixels grey).

    Parameters
    ----------
    path : str or PathLike
    data : array_like, shape (H, W)
        Values, top row first.
    title : str
    unit : str
        Colour-bar label (e.g. ``"uv error (texels)"``).
    vmax : float, optional
        Top of the colour scale (default: the finite maximum, or 1 when it is 0).
    scale : int
        Pixel magnification of the Pillow back end (nearest neighbour).

    Returns
    -------
    str
        ``path``.
    """
    path = os.fspath(path)
    data = np.asarray(data, dtype=np.float64)
    finite = _finite(data)
    top = float(vmax) if vmax is not None else (float(finite.max()) if finite.size else 1.0)
    top = top if top > 0 else 1.0
    if plt is not None:
        h, w = data.shape
        fig, ax = plt.subplots(figsize=(max(4.0, w * scale / _DPI + 1.6), max(3.0, h * scale / _DPI + 0.8)), dpi=_DPI)
        cmap = plt.get_cmap("viridis").with_extremes(bad="#808080")
        im = ax.imshow(np.ma.masked_invalid(data), cmap=cmap, vmin=0.0, vmax=top, interpolation="nearest")
        fig.colorbar(im, ax=ax, label=unit)
        ax.set(title=title, xlabel="x (pixels)", ylabel="y (pixels)")
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)
        return path
    rgb = _viridis_like(np.nan_to_num(data / top))
    rgb[~np.isfinite(data)] = 128
    body = Image.fromarray(rgb, "RGB").resize((data.shape[1] * scale, data.shape[0] * scale), Image.NEAREST)
    bar_h = body.height
    img = Image.new("RGB", (body.width + 150, body.height + 58), "white")
    img.paste(body, (10, 30))
    d = ImageDraw.Draw(img)
    d.text((img.width / 2, 8), title, fill="black", font=_font(14), anchor="mt")
    d.rectangle([9, 29, 10 + body.width, 30 + body.height], outline="black")
    ramp = _viridis_like(np.linspace(1.0, 0.0, bar_h))[:, None, :].repeat(16, axis=1)
    bx = body.width + 24
    img.paste(Image.fromarray(ramp, "RGB"), (bx, 30))
    d.rectangle([bx - 1, 29, bx + 16, 30 + bar_h], outline="black")
    for t in nice_ticks(0.0, top, 4):
        if t > top * (1 + 1e-9):
            continue
        y = 30 + bar_h - 1 - t / top * (bar_h - 1)
        d.line([(bx + 16, y), (bx + 21, y)], fill="black")
        d.text((bx + 24, y), _fmt(t), fill="black", font=_font(11), anchor="lm")
    d.text((10, img.height - 6), unit + ";  grey: no fragment", fill="black", font=_font(11), anchor="lb")
    img.save(path)
    return path


def filmstrip(path, rows, column_labels, *, title=""):
    """A grid of images: one row per label, the same columns in every row.

    Parameters
    ----------
    path : str or PathLike
    rows : list of (str, list of PIL.Image.Image)
        Row label and its images (all the same size).
    column_labels : sequence of str
        One per column (e.g. ``"t = 1.25 s"``).
    title : str

    Returns
    -------
    str
        ``path``.
    """
    path = os.fspath(path)
    if not rows or not rows[0][1]:
        raise ValueError("filmstrip needs at least one row with one image")
    w, h = rows[0][1][0].size
    label_w, head, gap = 110, 46 if title else 24, 4
    n_cols = len(rows[0][1])
    img = Image.new("RGB", (label_w + n_cols * (w + gap), head + len(rows) * (h + gap)), "white")
    d = ImageDraw.Draw(img)
    if title:
        d.text((img.width / 2, 6), title, fill="black", font=_font(14), anchor="mt")
    for j, label in enumerate(column_labels):
        d.text((label_w + j * (w + gap) + w / 2, head - 4), label, fill="black", font=_font(12), anchor="mb")
    for i, (label, images) in enumerate(rows):
        y = head + i * (h + gap)
        d.text((label_w - 8, y + h / 2), label, fill="black", font=_font(13), anchor="rm")
        for j, im in enumerate(images):
            img.paste(im.convert("RGB"), (label_w + j * (w + gap), y))
    img.save(path)
    return path
