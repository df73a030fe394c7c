"""Pictures of 2D packings: disks drawn to scale.

:func:`render2d` draws a :class:`~btr.packing.Packing` of disks as a
matplotlib figure and optionally writes it to an image file.  A panel of
fewer than ``RASTER_MIN_DISKS`` disks draws them as one
:class:`matplotlib.collections.EllipseCollection` (diameters in data
units, vector output in PDF and SVG); a larger one draws them into one
RGBA image on the panel's pixel grid by exact pixel coverage
(:func:`btr.backend.raster.raster_disks`), shown with ``AxesImage`` in
the same axes, which keeps a picture of 10^6 disks well under a second
of drawing.  Axes, walls, legend and colour bar are the same either way.
Figures are built from :class:`matplotlib.figure.Figure`
with an Agg canvas, so the pyplot state and the global backend are never
touched.

Lengths (positions, radii, windows) are in the packing's length units;
picture sizes are in pixels (``width_px``) and dots per inch (``dpi``).
"""

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection
from matplotlib.colors import Normalize, to_rgba, to_rgba_array
from matplotlib.cm import ScalarMappable
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from matplotlib.transforms import IdentityTransform
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Rectangle
import matplotlib

from .._checks import count, finite, positive_finite
from ..backend.raster import finish_rgba, raster_disks
from ..backend.table import CYLINDER
from ..errors import ConfigurationError
from .files import save_figure

__all__ = ["render2d", "disks_in_window", "COLOR_BY_MODES"]

#: accepted values of ``color_by``
COLOR_BY_MODES = ("radius", "order", "none")

#: at most this many distinct radii are drawn as classes with a legend
MAX_RADIUS_CLASSES = 8

#: disks whose diameter on screen is below this (pixels) are drawn without
#: outlines: an outline would cover the whole disk
MIN_OUTLINED_DIAMETER_PX = 4.0

#: from this many disks in a panel on, they are drawn into one raster image
#: (exact pixel coverage, :mod:`btr.backend.raster`) instead of as patches
RASTER_MIN_DISKS = 20_000

UNIFORM_COLOR = "0.45"
EDGE_COLOR = "0.1"
SURFACE_COLOR = "0.12"
HOLLOW_EDGE_COLOR = "0.6"
HOLLOW_FILL_COLOR = "0.82"   # non-surface disks too small for an outline
CONTINUOUS_CMAP = "viridis"
LINE_COLOR = "black"
CLOSEUP_COLOR = "tab:red"

# layout, in points (converted with the figure's dpi)
_MARGIN_LEFT_PT = 42.0
_MARGIN_RIGHT_PT = 14.0
_MARGIN_TOP_PT = 8.0
_TITLE_PT = 22.0
_TICKS_BELOW_PT = 22.0
_PANEL_GAP_PT = 30.0
_COLORBAR_STRIP_PT = 48.0
_LEGEND_STRIP_PT = 30.0
_TICK_FONT_PT = 7.0


def render2d(packing, path=None, *, color_by="radius", highlight_surface=False, window=None,
             closeups=None, width_px=1600, dpi=100, title=None, ax=None, raster=None):
    """Draw a 2D packing, disks to scale, and optionally save the picture.

    Parameters
    ----------
    packing : btr.Packing
        A 2D packing: ``positions`` (N, 2) with the height last, ``radii``
        (N,), ``surface`` (N,) bool, ``container``.
    path : str or os.PathLike, optional
        Image file to write (PNG, or any format matplotlib knows, chosen by
        the file name's extension).  The file is written atomically: a
        temporary file in the same directory, renamed over ``path`` when
        complete; on any error no file is left behind.
    color_by : {"radius", "order", "none"}
        ``"radius"``: one colour per radius class with a legend when there
        are at most 8 distinct radii (two classes: small disks dark, large
        ones light, as in the paper's bidisperse heap), otherwise a
        continuous colormap with a colorbar.  ``"order"``: deposition order
        (index in the packing), colormap and colorbar.  ``"none"``: one
        uniform colour.
    highlight_surface : bool
        Draw surface particles (``packing.surface`` True) filled, with the
        colours of ``color_by`` (dark for ``"none"``), and all the others
        hollow, a light outline only (light filled disks when they are too
        small on screen for an outline).
    window : tuple of 4 floats, optional
        ``(x0, x1, y0, y1)`` in length units: draw only that region.  Only
        disks intersecting it are handed to matplotlib, so a close-up of a
        large packing is fast.  Default: the whole packing (for a box or a
        periodic cell, its full width).
    closeups : sequence of (x0, x1, y0, y1), optional
        Make a figure with the overview (the whole packing, or ``window``)
        on top and one panel per close-up region below, side by side; each
        region is outlined and numbered on the overview.
    width_px : int
        Width of the figure in pixels (>= 64).  Its height follows from the
        aspect ratio of the drawn regions (equal scales in x and y).
    dpi : float
        Dots per inch: with ``width_px`` it sets the figure size in inches
        (``width_px / dpi``) and so the size of texts and lines in pixels.
    title : str, optional
        Title above the overview.
    ax : matplotlib.axes.Axes, optional
        Draw the packing into these axes (one panel; ``closeups`` is not
        allowed then) instead of a new figure; ``width_px`` is ignored.
    raster : bool, optional
        How the disks of a panel are drawn.  ``True``: into one RGBA image
        on the panel's pixel grid, each pixel coloured by the exact area
        the disks cover in it (:mod:`btr.backend.raster`; a disk smaller
        than a pixel adds its area fraction), shown inside the axes with
        the walls, ticks and keys drawn as usual; fast for millions of
        disks.  ``False``: one matplotlib patch per disk (vector output in
        PDF and SVG).  ``None`` (default): the image for a panel of at
        least ``RASTER_MIN_DISKS`` disks, patches below.

    Returns
    -------
    matplotlib.figure.Figure
        The new figure, or ``ax.figure`` when ``ax`` is given.  The figure
        is not registered with pyplot, so nothing needs closing; it can be
        saved again or dropped.

    Raises
    ------
    btr.ConfigurationError
        An invalid argument: unknown ``color_by``, malformed window, a
        packing that is not 2D, ``closeups`` together with ``ax``...
    OSError
        The image could not be written (for instance, the directory does
        not exist); no file is left behind.
    ValueError
        matplotlib does not know the image format of ``path``.
    """
    if packing.dim != 2:
        raise ConfigurationError(f"render2d draws 2D packings, this one is {packing.dim}D")
    if not isinstance(color_by, str) or color_by not in COLOR_BY_MODES:
        raise ConfigurationError(
            f"unknown color_by {color_by!r}; expected one of "
            + ", ".join(repr(mode) for mode in COLOR_BY_MODES))
    highlight_surface = bool(highlight_surface)
    width_px = count(width_px, "width_px", minimum=64)
    dpi = positive_finite(dpi, "dpi")
    if window is not None:
        window = _checked_window(window, "window")
    closeup_windows = [] if closeups is None else [
        _checked_window(region, f"close-up {number}")
        for number, region in enumerate(_as_list(closeups, "closeups"), start=1)]
    if ax is not None and closeup_windows:
        raise ConfigurationError("closeups need a figure of their own; do not pass ax")

    disks = _DrawableDisks(packing)
    style = _Style(packing, color_by, highlight_surface)
    overview_window = window if window is not None else _overview_window(packing)

    if ax is None:
        figure, overview_ax, closeup_axes, key_boxes = _layout(
            overview_window, closeup_windows, width_px, dpi, title,
            has_legend=bool(style.legend_handles()), has_colorbar=style.has_colorbar)
        created = True
    else:
        figure, overview_ax, closeup_axes, key_boxes = ax.figure, ax, [], None
        if title is not None:
            ax.set_title(title)
        created = False

    if raster is not None:
        raster = bool(raster)
    _draw_panel(overview_ax, disks, style, overview_window, packing, raster)
    for number, (closeup_ax, region) in enumerate(zip(closeup_axes, closeup_windows), start=1):
        _draw_panel(closeup_ax, disks, style, region, packing, raster)
        closeup_ax.set_title(
            f"{number}: x {region[0]:g} to {region[1]:g}, y {region[2]:g} to {region[3]:g}",
            fontsize=_TICK_FONT_PT + 1)
        x0, x1, y0, y1 = region
        overview_ax.add_patch(Rectangle(
            (x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor=CLOSEUP_COLOR, linewidth=1.0,
            zorder=4, label=f"close-up {number}"))
        overview_ax.annotate(
            str(number), (x0, y1), xytext=(0, 2), textcoords="offset points",
            color=CLOSEUP_COLOR, fontsize=_TICK_FONT_PT + 1, ha="left", va="bottom",
            annotation_clip=False, zorder=4)
    style.add_key(figure, overview_ax, key_boxes)

    if path is not None:
        save_figure(figure, path, dpi if created else None)
    return figure


def disks_in_window(positions, radii, window):
    """Indices of the disks that intersect a rectangle.

    A disk intersects the rectangle when the point of the rectangle nearest
    to its centre is at most one radius away (touching counts).

    Parameters
    ----------
    positions : array_like, shape (N, 2)
        Disk centres (x, height), length units.
    radii : array_like, shape (N,)
        Disk radii, length units.
    window : tuple of 4 floats
        ``(x0, x1, y0, y1)`` with ``x0 < x1`` and ``y0 < y1``, length units.

    Returns
    -------
    numpy.ndarray of int64, shape (M,)
        Increasing indices into ``positions`` of the intersecting disks.

    Examples
    --------
    >>> disks_in_window([[0.5, 1.5], [3.0, 0.0], [1.8, 1.8]], [1.0, 1.0, 1.0],
    ...                 (1.0, 2.0, 1.0, 2.0)).tolist()
    [0, 2]
    """
    x0, x1, y0, y1 = _checked_window(window, "window")
    positions = np.asarray(positions, dtype=np.float64)
    radii = np.asarray(radii, dtype=np.float64)
    if positions.ndim != 2 or positions.shape[1] != 2 or radii.shape != positions.shape[:1]:
        raise ConfigurationError("positions must have shape (N, 2) and radii shape (N,)")
    x = positions[:, 0]
    y = positions[:, 1]
    # distance from the centre to the rectangle along each axis (0 inside)
    dx = np.maximum(np.maximum(x0 - x, x - x1), 0.0)
    dy = np.maximum(np.maximum(y0 - y, y - y1), 0.0)
    return np.flatnonzero(dx * dx + dy * dy <= radii * radii).astype(np.int64)


# ----------------------------------------------------------------------------
# what to draw


class _DrawableDisks:
    """The packing's disks, plus for a periodic cell the images (shifted by
    one period) of the disks that cross the cell edges.

    ``positions`` (M, 2) and ``radii`` (M,) in length units; ``source``
    (M,) int64 gives each drawn disk's index in the packing.
    """

    def __init__(self, packing):
        positions = packing.positions
        radii = packing.radii
        source = np.arange(packing.n, dtype=np.int64)
        period = float(packing.container.for_dim(2).periods(2)[0])
        if period > 0 and packing.n:
            x = positions[:, 0]
            left = np.flatnonzero(x - radii < 0.0)
            right = np.flatnonzero(x + radii > period)
            shift_left = np.array([period, 0.0])
            positions = np.concatenate(
                [positions, positions[left] + shift_left, positions[right] - shift_left])
            radii = np.concatenate([radii, radii[left], radii[right]])
            source = np.concatenate([source, left, right])
        self.positions = positions
        self.radii = radii
        self.source = source

    def select(self, window):
        """Indices (into the drawable disks) of those intersecting ``window``."""
        return disks_in_window(self.positions, self.radii, window)


class _Style:
    """Colours of the disks (the same in every panel) and their key: a
    legend (radius classes, surface / interior) and/or a colorbar."""

    def __init__(self, packing, color_by, highlight_surface):
        self.highlight_surface = highlight_surface
        self.surface = packing.surface
        self.uniform = to_rgba(SURFACE_COLOR if highlight_surface else UNIFORM_COLOR)
        self.class_of_disk = None      # (N,) int, index into class_colors
        self.class_colors = None       # (K, 4) RGBA
        self.class_radii = None        # (K,) length units
        self.values = None             # (N,) values for the colormap
        self.norm = None
        self.cmap = matplotlib.colormaps[CONTINUOUS_CMAP]
        self.colorbar_label = None
        if color_by == "radius" and packing.n:
            class_radii, class_of_disk = np.unique(packing.radii, return_inverse=True)
            if class_radii.size <= MAX_RADIUS_CLASSES:
                self.class_radii = class_radii
                self.class_of_disk = class_of_disk.ravel()
                if class_radii.size == 1:
                    self.class_colors = to_rgba_array([self.uniform])
                else:
                    self.class_colors = _radius_class_colors(class_radii.size)
            else:
                self.values = packing.radii
                self.norm = Normalize(class_radii[0], class_radii[-1])
                self.colorbar_label = "radius"
        elif color_by == "order" and packing.n:
            self.values = np.arange(packing.n, dtype=np.float64)
            self.norm = Normalize(0.0, max(packing.n - 1, 1))
            self.colorbar_label = "deposition order"

    @property
    def has_colorbar(self):
        """True when the colours come from a continuous colormap."""
        return self.values is not None

    def face_colors(self, indices):
        """RGBA (M, 4) fill colours of the packing's disks ``indices``."""
        if self.class_of_disk is not None:
            return self.class_colors[self.class_of_disk[indices]]
        if self.values is not None:
            return self.cmap(self.norm(self.values[indices]))
        return np.tile(self.uniform, (indices.size, 1))

    def legend_handles(self):
        """Legend entries (matplotlib patches), possibly none."""
        handles = []
        prefix = "surface, " if self.highlight_surface else ""
        if self.class_radii is not None:
            handles += [Patch(facecolor=color, edgecolor=EDGE_COLOR, linewidth=0.5,
                              label=f"{prefix}r = {radius:g}")
                        for color, radius in zip(self.class_colors, self.class_radii)]
        if self.highlight_surface:
            if not handles and not self.has_colorbar:
                handles.append(Patch(facecolor=self.uniform, edgecolor=EDGE_COLOR,
                                     linewidth=0.5, label="surface"))
            handles.append(Patch(facecolor="none", edgecolor=HOLLOW_EDGE_COLOR, linewidth=0.8,
                                 label="not on the surface"))
        return handles

    def add_key(self, figure, ax, key_boxes):
        """Draw the legend and the colorbar: into the figure strips
        ``key_boxes`` (dict with ``"legend"`` and ``"colorbar"`` boxes,
        [left, bottom, width, height] in figure fractions) when given,
        otherwise next to ``ax``."""
        handles = self.legend_handles()
        if handles:
            if key_boxes is None:
                ax.legend(handles=handles, fontsize=_TICK_FONT_PT + 1, loc="upper right")
            else:
                left, bottom, width, height = key_boxes["legend"]
                figure.legend(handles=handles, loc="center",
                              bbox_to_anchor=(left + width / 2, bottom + height / 2),
                              ncol=len(handles), frameon=False, fontsize=_TICK_FONT_PT + 1)
        if self.has_colorbar:
            mappable = ScalarMappable(norm=self.norm, cmap=self.cmap)
            if key_boxes is None:
                colorbar = figure.colorbar(mappable, ax=ax, orientation="vertical", fraction=0.05)
            else:
                colorbar_ax = figure.add_axes(key_boxes["colorbar"], label="colorbar")
                colorbar = figure.colorbar(mappable, cax=colorbar_ax, orientation="horizontal")
            colorbar.set_label(self.colorbar_label, fontsize=_TICK_FONT_PT + 1)
            colorbar.ax.tick_params(labelsize=_TICK_FONT_PT)


def _radius_class_colors(class_count):
    """(K, 4) RGBA colours of K radius classes, smallest radius darkest."""
    if class_count <= 2:
        return to_rgba_array(["0.2", "0.85"][:class_count])
    return matplotlib.colormaps[CONTINUOUS_CMAP](np.linspace(0.0, 0.95, class_count))


# ----------------------------------------------------------------------------
# drawing


def _draw_panel(ax, disks, style, window, packing, raster=None):
    """Draw the disks intersecting ``window`` (x0, x1, y0, y1) into ``ax``,
    with the floor and the container's walls or cell edges; the disks as
    one raster image (``raster`` True), as patches (False), or as a raster
    from ``RASTER_MIN_DISKS`` disks on (None)."""
    x0, x1, y0, y1 = window
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    ax.tick_params(labelsize=_TICK_FONT_PT)

    selected = disks.select(window)
    source = disks.source[selected]
    diameter_px = _typical_diameter_px(ax, window, disks.radii[selected])
    outline_px = min(1.0, 0.08 * diameter_px) if diameter_px >= MIN_OUTLINED_DIAMETER_PX else 0.0

    # (drawable disk indices, fill RGBA (M, 4), outline colour, outline
    # width in pixels, label), drawn as patches or into one raster image
    groups = []
    if style.highlight_surface:
        on_surface = style.surface[source]
        hollow = selected[~on_surface]
        if outline_px > 0.0:
            groups.append((hollow, "none", HOLLOW_EDGE_COLOR, max(outline_px, 0.6),
                           "interior disks"))
        else:
            groups.append((hollow, HOLLOW_FILL_COLOR, "none", 0.0, "interior disks"))
        filled = selected[on_surface]
        groups.append((filled, style.face_colors(disks.source[filled]), EDGE_COLOR, outline_px,
                       "surface disks"))
    else:
        groups.append((selected, style.face_colors(source), EDGE_COLOR, outline_px, "disks"))
    if raster is None:
        raster = selected.size >= RASTER_MIN_DISKS
    if raster:
        _add_raster(ax, disks, groups)
    else:
        points_per_px = 72.0 / ax.figure.dpi
        for indices, facecolors, edgecolors, width_px, label in groups:
            _add_disks(ax, disks, indices, facecolors=facecolors, edgecolors=edgecolors,
                       linewidth_pt=width_px * points_per_px, label=label)

    line_width = 1.0
    container = packing.container.for_dim(2)
    top = max(y1, 0.0)
    for wall in container.boundaries(2):
        if wall.kind == CYLINDER:   # a drum's wall
            ax.add_patch(Circle((wall.centre_x, wall.centre_height), wall.radius, fill=False,
                                color=LINE_COLOR, linewidth=line_width, zorder=3,
                                label="drum wall"))
        elif wall.is_floor:
            ax.axhline(0.0, color=LINE_COLOR, linewidth=line_width, zorder=3, label="floor")
        elif wall.axis == 0:   # a side wall, from the floor up
            ax.add_line(Line2D([wall.offset, wall.offset], [0.0, top], color=LINE_COLOR,
                               linewidth=line_width, zorder=3, label="wall"))
        else:                # a horizontal one, across the panel
            ax.axhline(wall.offset, color=LINE_COLOR, linewidth=line_width, zorder=3,
                       label="wall")
    period = float(container.periods(2)[0])
    if period > 0:
        # the cell [0, period): its edges where the images begin
        for edge_x in (0.0, period):
            ax.add_line(Line2D([edge_x, edge_x], [0.0, top], color=LINE_COLOR,
                               linewidth=line_width, linestyle="--", zorder=3,
                               label="periodic edge"))


def _add_disks(ax, disks, indices, *, facecolors, edgecolors, linewidth_pt, label):
    """One EllipseCollection of the drawable disks ``indices`` (nothing if empty)."""
    if indices.size == 0:
        return None
    diameters = 2.0 * disks.radii[indices]
    collection = EllipseCollection(
        diameters, diameters, 0.0, units="xy", offsets=disks.positions[indices],
        offset_transform=ax.transData, facecolors=facecolors, edgecolors=edgecolors,
        linewidths=linewidth_pt, antialiased=True, zorder=2, label=label)
    ax.add_collection(collection, autolim=False)
    return collection


def _add_raster(ax, disks, groups):
    """All the disks of ``groups`` drawn by :func:`~btr.backend.raster.raster_disks`
    into one RGBA image on the pixel grid of ``ax`` (one image pixel per
    screen pixel at the figure's dpi), shown with its corners at the data
    coordinates of those pixels, so that it stays in place if the figure
    is resized or saved at another dpi (then resampled)."""
    groups = [group for group in groups if group[0].size]
    if not groups:
        return None
    indices = np.concatenate([group[0] for group in groups])
    fill = np.concatenate([_rgba_rows(group[1], group[0].size) for group in groups])
    edge = np.concatenate([_rgba_rows(group[2], group[0].size) for group in groups])
    edge_width = np.concatenate([np.full(group[0].size, float(group[3])) for group in groups])

    ax.apply_aspect()   # the axes box that equal scales give, before drawing
    box = ax.bbox       # display pixels
    left, right = round(box.x0), round(box.x1)
    bottom, top = round(box.y0), round(box.y1)
    width, height = max(right - left, 1), max(top - bottom, 1)
    right, top = left + width, bottom + height
    (x_left, y_bottom), (x_right, y_top) = ax.transData.inverted().transform(
        [(left, bottom), (right, top)])
    scale_x = width / (x_right - x_left)     # pixels per length unit
    scale_y = height / (y_top - y_bottom)
    positions = disks.positions[indices]
    image = np.zeros((height, width, 4))
    raster_disks(np.ascontiguousarray((positions[:, 0] - x_left) * scale_x),
                 np.ascontiguousarray((positions[:, 1] - y_bottom) * scale_y),
                 disks.radii[indices] * np.sqrt(scale_x * scale_y), fill, edge, edge_width,
                 image)
    picture = _PixelGridImage(ax, interpolation="nearest", origin="lower",
                        extent=(x_left, x_right, y_bottom, y_top), zorder=2,
                        label=groups[0][4] if len(groups) == 1 else "disks")
    picture.set_data(finish_rgba(image))
    picture.set_clip_path(ax.patch)
    ax.add_image(picture)
    return picture


class _PixelGridImage(AxesImage):
    """An image computed for the screen pixels it covers: drawn as it is
    while its corners still fall on those pixel corners (no resampling, the
    costly part of drawing a large image), resampled like any image
    otherwise (a figure resized or saved at another dpi)."""

    def make_image(self, renderer, magnification=1.0, unsampled=False):
        if not unsampled and magnification == 1.0:
            x0, x1, y0, y1 = self.get_extent()
            (left, bottom), (right, top) = self.get_transform().transform([(x0, y0), (x1, y1)])
            rows, columns = self._A.shape[:2]
            corners = np.array([left, bottom, right, top])
            if (np.all(np.abs(corners - np.round(corners)) < 1e-6)
                    and round(right - left) == columns and round(top - bottom) == rows):
                return self._A, round(left), round(bottom), IdentityTransform()
        return super().make_image(renderer, magnification, unsampled)


def _rgba_rows(colors, count):
    """(count, 4) float64 RGBA: one colour repeated (``"none"``:
    transparent), or the given rows."""
    colors = to_rgba_array(colors)
    if colors.shape[0] == 0:     # "none"
        colors = np.zeros((1, 4))
    if colors.shape[0] == 1:
        return np.repeat(colors, count, axis=0)
    return np.ascontiguousarray(colors, dtype=np.float64)


def _typical_diameter_px(ax, window, radii):
    """Median diameter (pixels) of disks of ``radii`` in ``ax`` showing
    ``window`` at equal scales (0 when there are none)."""
    if radii.size == 0:
        return 0.0
    x0, x1, y0, y1 = window
    box = ax.get_position()
    figure_width_px, figure_height_px = ax.figure.bbox.size
    px_per_unit = min(box.width * figure_width_px / (x1 - x0),
                      box.height * figure_height_px / (y1 - y0))
    return float(2.0 * np.median(radii) * px_per_unit)


def _overview_window(packing):
    """(x0, x1, y0, y1) showing the whole packing (and the walls or the
    periodic cell) with a small margin, length units."""
    container = packing.container.for_dim(2)
    if packing.n:
        left = float(np.min(packing.positions[:, 0] - packing.radii))
        right = float(np.max(packing.positions[:, 0] + packing.radii))
        top = float(np.max(packing.positions[:, 1] + packing.radii))
        rmax = float(np.max(packing.radii))
    else:
        left, right, top, rmax = -1.0, 1.0, 1.0, 0.0
    extent = container.lateral_extent(2)
    if extent is not None:
        left, right = (float(bound) for bound in extent[0])
        if not packing.n:
            top = 0.25 * (right - left)
    for wall in container.boundaries(2):
        if wall.kind == CYLINDER:   # the whole drum
            top = max(top, wall.centre_height + wall.radius)
    top = max(top, 0.0)
    x_span = right - left
    y_span = max(top, rmax, 1e-12 * x_span)
    x_pad = 0.01 * x_span
    if container.periods(2)[0] > 0:
        x_pad += rmax   # the images of disks crossing the cell edges
    y_pad = 0.02 * y_span + 0.002 * x_span
    return (left - x_pad, right + x_pad, -y_pad, top + y_pad)


# ----------------------------------------------------------------------------
# figure layout


def _layout(overview_window, closeup_windows, width_px, dpi, title, *, has_legend,
            has_colorbar):
    """New figure with its axes placed so that every region is drawn at
    equal scales with little white space.

    Returns ``(figure, overview_ax, closeup_axes, key_boxes)``; sizes are
    planned in pixels, ``key_boxes`` maps ``"legend"`` and ``"colorbar"``
    (those requested) to [left, bottom, width, height] in figure fractions.
    """
    px = dpi / 72.0    # pixels per point
    left = _MARGIN_LEFT_PT * px
    right = _MARGIN_RIGHT_PT * px
    if left + right > 0.5 * width_px:   # a narrow picture: shrink the margins
        shrink = 0.5 * width_px / (left + right)
        left, right = left * shrink, right * shrink
    usable_width = width_px - left - right
    top_margin = (_MARGIN_TOP_PT + (_TITLE_PT if title else 0.0)) * px
    below_ticks = _TICKS_BELOW_PT * px
    gap = _PANEL_GAP_PT * px
    max_panel_height = 2.0 * width_px

    overview_height = _panel_height(overview_window, usable_width, max_panel_height)
    closeup_count = len(closeup_windows)
    if closeup_count:
        closeup_width = max((usable_width - (closeup_count - 1) * gap) / closeup_count, 8.0)
        closeup_height = max(_panel_height(region, closeup_width, width_px)
                             for region in closeup_windows)
        closeup_title = (_TICK_FONT_PT + 6.0) * px
    else:
        closeup_width = closeup_height = closeup_title = 0.0
    legend_height = _LEGEND_STRIP_PT * px if has_legend else 0.0
    colorbar_height = _COLORBAR_STRIP_PT * px if has_colorbar else 0.0

    height = top_margin + overview_height + below_ticks
    if closeup_count:
        height += gap + closeup_title + closeup_height + below_ticks
    height += legend_height + colorbar_height
    height_px = int(np.ceil(height))

    figure = Figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)
    FigureCanvasAgg(figure)

    def fractions(x, y_top, w, h):
        """[left, bottom, width, height] from pixels measured from the top."""
        return [x / width_px, 1.0 - (y_top + h) / height_px, w / width_px, h / height_px]

    cursor = top_margin
    overview_ax = figure.add_axes(fractions(left, cursor, usable_width, overview_height),
                                  label="overview")
    overview_ax.set_anchor("C")
    if title:
        figure.text(0.5, 1.0 - (_MARGIN_TOP_PT * px) / height_px, title, ha="center",
                    va="top", fontsize=_TICK_FONT_PT + 4)
    cursor += overview_height + below_ticks
    closeup_axes = []
    if closeup_count:
        cursor += gap + closeup_title
        for number in range(closeup_count):
            x = left + number * (closeup_width + gap)
            closeup_ax = figure.add_axes(fractions(x, cursor, closeup_width, closeup_height),
                                         label=f"close-up {number + 1}")
            closeup_ax.set_anchor("N")
            closeup_axes.append(closeup_ax)
        cursor += closeup_height + below_ticks
    key_boxes = key_boxes_below(fractions, cursor, left, usable_width, width_px,
                                has_legend and legend_height, has_colorbar and colorbar_height)
    return figure, overview_ax, closeup_axes, key_boxes


def key_boxes_below(fractions, cursor, left, usable_width, width_px, legend_height,
                    colorbar_height):
    """Boxes (figure fractions) for the legend and the colour bar stacked
    from pixel row ``cursor`` down; a height of 0 (or False) omits the key.
    Shared by the 2D and 3D layouts."""
    boxes = {}
    if legend_height:
        boxes["legend"] = fractions(left, cursor, usable_width, legend_height)
        cursor += legend_height
    if colorbar_height:
        bar_width = 0.4 * width_px
        boxes["colorbar"] = fractions(0.5 * (width_px - bar_width),
                                      cursor + 0.15 * colorbar_height,
                                      bar_width, 0.22 * colorbar_height)
    return boxes


def _panel_height(window, panel_width, max_height):
    """Height (pixels) of a panel ``panel_width`` pixels wide that shows
    ``window`` at equal scales, kept within [8, max_height]."""
    x0, x1, y0, y1 = window
    return float(np.clip(panel_width * (y1 - y0) / (x1 - x0), 8.0, max_height))


# ----------------------------------------------------------------------------
# checks and files


def _checked_window(window, name):
    """``(x0, x1, y0, y1)`` as floats, or ConfigurationError."""
    try:
        values = tuple(window)
    except TypeError:
        raise ConfigurationError(f"{name} must be (x0, x1, y0, y1), got {window!r}") from None
    if len(values) != 4:
        raise ConfigurationError(f"{name} must be (x0, x1, y0, y1), got {window!r}")
    x0, x1, y0, y1 = (finite(value, name) for value in values)
    if not (x0 < x1 and y0 < y1):
        raise ConfigurationError(f"{name} {window!r} needs x0 < x1 and y0 < y1")
    return x0, x1, y0, y1


def _as_list(items, name):
    """``items`` as a list of regions; a single (x0, x1, y0, y1) is refused
    so that it is not taken for four regions."""
    try:
        regions = list(items)
    except TypeError:
        raise ConfigurationError(f"{name} must be a list of (x0, x1, y0, y1)") from None
    if regions and all(np.isscalar(value) for value in regions):
        raise ConfigurationError(
            f"{name} must be a list of (x0, x1, y0, y1) regions, got one region {items!r}; "
            "wrap it in a list")
    return regions
