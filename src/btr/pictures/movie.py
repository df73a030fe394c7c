"""Growth movies: the packing built particle by particle in deposition order.

2D packings are drawn as disks; 3D packings as shaded spheres through the
camera of :func:`btr.pictures.render3d` (same projection, painter's order,
colours, floor and walls).  In 3D the projection and the back-to-front order
are computed once for all spheres; frame k draws, in that order, the spheres
deposited so far, in one collection whose offsets, sizes and colours are
updated from frame to frame.  The axes limits are those of the final packing
in every frame, so the picture does not jump.
"""
import os

import numpy as np
from matplotlib import colormaps
from matplotlib.animation import PillowWriter, writers
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection
from matplotlib.figure import Figure

from .._atomic import atomic_path
from .._checks import count, finite
from ..errors import ConfigurationError
from .render3d import (
    COLOR_BY_MODES_3D,
    VIEWS,
    _Camera,
    _draw_view,
    _HeightStyle,
    _Scene,
)

#: default camera of the 3D movies (as :func:`btr.pictures.render3d`)
DEFAULT_VIEW = "perspective"
DEFAULT_ELEVATION_DEG = 25.0
DEFAULT_AZIMUTH_DEG = -60.0


def _colors(packing, color_by):
    radii = packing.radii
    if color_by == "order":
        values = np.linspace(0.0, 1.0, packing.n)
    elif color_by == "radius":
        spread = radii.max() - radii.min()
        values = (radii - radii.min()) / spread if spread > 0 else np.full(packing.n, 0.5)
    else:
        raise ConfigurationError(f"color_by must be 'radius' or 'order', got {color_by!r}")
    return colormaps["viridis"](0.15 + 0.7 * values)


def movie_writer(path, fps):
    """The matplotlib writer for a movie at ``path``: ``.gif`` (Pillow) or
    ``.mp4`` (ffmpeg, which must be on the PATH); ConfigurationError else."""
    extension = os.path.splitext(os.fspath(path))[1].lower()
    if extension == ".gif":
        return PillowWriter(fps=fps)
    if extension == ".mp4":
        if not writers.is_available("ffmpeg"):
            raise ConfigurationError("an .mp4 movie needs ffmpeg; write a .gif instead")
        return writers["ffmpeg"](fps=fps)
    raise ConfigurationError(f"a movie is .gif or .mp4, not {extension or 'no extension'!r}")


def movie(packing, path, *, frames=60, fps=12, color_by=None, width_px=800, view=None,
          elevation_deg=None, azimuth_deg=None, shade=True):
    """Write an animation of the packing growing in deposition order.

    Args:
        packing: a 2D or 3D :class:`~btr.packing.Packing`.
        path: ``.gif`` (Pillow) or ``.mp4`` (needs ffmpeg on the PATH); written
            atomically (on any error no file is left behind).
        frames: number of frames (at most N); frame k shows the first
            ``N k / frames`` particles.
        fps: frames per second.
        color_by: 2D: ``"radius"`` (default) or ``"order"``.  3D: ``"height"``
            (default), ``"radius"``, ``"order"`` or ``"none"``, the colours of
            :func:`~btr.pictures.render3d`, scaled on the final packing.
        width_px: width of the movie in pixels (>= 64).
        view: 3D only: ``"perspective"`` (default) or ``"orthographic"``.
        elevation_deg: 3D only: camera elevation, degrees in [0, 90] (default 25).
        azimuth_deg: 3D only: camera azimuth, degrees (default -60).
        shade: 3D only: shaded spheres (darker rim, highlight) as in
            :func:`~btr.pictures.render3d`; ``False`` draws flat disks (one
            disk per sphere instead of three, about 1.6 times faster).

    Cost in 3D: every frame redraws all its spheres (hidden ones included),
    so a movie costs about ``frames / 2`` pictures of the whole packing:
    10^5 spheres with the defaults (60 frames, 800 px, shaded) took 61 s on
    one core (``btr render FILE --movie OUT.gif``), 39 s with ``shade=False``;
    the cost is linear in ``frames`` and in N.

    Returns:
        the number of frames written.
    """
    if packing.dim not in (2, 3):
        raise ConfigurationError(f"movies are drawn for 2D and 3D packings, not {packing.dim}D")
    if packing.n == 0:
        raise ConfigurationError("the packing is empty")
    # no more frames than particles: frame k adds at least one particle
    frames = min(count(frames, "frames", minimum=1), packing.n)
    fps = count(fps, "fps", minimum=1)
    width_px = count(width_px, "width_px", minimum=64)
    path = os.fspath(path)
    writer = movie_writer(path, fps)
    stops = np.unique(np.round(np.linspace(0, packing.n, frames + 1)).astype(int))
    dpi = 100
    if packing.dim == 2:
        for given, name in ((view, "view"), (elevation_deg, "elevation_deg"),
                            (azimuth_deg, "azimuth_deg")):
            if given is not None:
                raise ConfigurationError(f"{name} is for 3D packings")
        figure, draw = _growth_2d(packing, stops, color_by or "radius", width_px, dpi)
    else:
        figure, draw = _growth_3d(packing, stops, color_by, width_px, dpi, view,
                                  elevation_deg, azimuth_deg, shade)
    # the writer directly, not FuncAnimation (which would draw every frame twice)
    with atomic_path(path) as tmp, writer.saving(figure, tmp, dpi):
        for frame in range(len(stops) - 1):
            draw(frame)
            writer.grab_frame()
    return len(stops) - 1


def _growth_2d(packing, stops, color_by, width_px, dpi):
    """(figure, draw(frame)): frame k adds the disks stops[k] to stops[k + 1]."""
    colors = _colors(packing, color_by)
    positions, radii = packing.positions, packing.radii
    x0 = float((positions[:, 0] - radii).min())
    x1 = float((positions[:, 0] + radii).max())
    extent = packing.container.for_dim(2).lateral_extent(2)
    if extent is not None:
        x0, x1 = (float(bound) for bound in extent[0])
    y1 = float((positions[:, 1] + radii).max())
    aspect = max(0.3, min(2.0, y1 / max(x1 - x0, 1e-300)))
    figure = Figure(figsize=(width_px / dpi, width_px * aspect / dpi), dpi=dpi)
    FigureCanvasAgg(figure)
    ax = figure.add_axes((0.02, 0.02, 0.96, 0.96))
    ax.set_xlim(x0, x1)
    ax.set_ylim(0.0, y1)
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.axhline(0.0, color="black", lw=1)
    label = ax.text(0.01, 0.99, "", transform=ax.transAxes, va="top", fontsize=9)

    def draw(frame):
        lo, hi = stops[frame], stops[frame + 1]
        ax.add_collection(EllipseCollection(
            2 * radii[lo:hi], 2 * radii[lo:hi], np.zeros(hi - lo), units="xy",
            offsets=positions[lo:hi], offset_transform=ax.transData,
            facecolors=colors[lo:hi], linewidths=0))
        label.set_text(f"N = {hi}")

    return figure, draw


def _growth_3d(packing, stops, color_by, width_px, dpi, view, elevation_deg, azimuth_deg,
               shade):
    """(figure, draw(frame)): frame k shows the spheres of index < stops[k + 1],
    back to front, through the camera of render3d."""
    view = DEFAULT_VIEW if view is None else view
    if not isinstance(view, str) or view not in VIEWS:
        raise ConfigurationError(f"unknown view {view!r}; expected 'perspective' or "
                                 "'orthographic'")
    color_by = "height" if color_by is None else color_by
    if not isinstance(color_by, str) or color_by not in COLOR_BY_MODES_3D:
        raise ConfigurationError(
            f"unknown color_by {color_by!r}; expected one of "
            + ", ".join(repr(mode) for mode in COLOR_BY_MODES_3D))
    elevation_deg = finite(DEFAULT_ELEVATION_DEG if elevation_deg is None else elevation_deg,
                           "elevation_deg")
    if not 0.0 <= elevation_deg <= 90.0:
        raise ConfigurationError(f"elevation_deg must be in [0, 90], got {elevation_deg:g}")
    azimuth_deg = finite(DEFAULT_AZIMUTH_DEG if azimuth_deg is None else azimuth_deg,
                         "azimuth_deg")

    # the projection and the painter's order, once, for the final packing
    scene = _Scene(packing, _Camera(packing, view, elevation_deg, azimuth_deg))
    style = _HeightStyle(packing, color_by)
    x0, x1, y0, y1 = scene.window
    aspect = max(0.3, min(2.0, (y1 - y0) / max(x1 - x0, 1e-300)))
    height_px = max(1, round(width_px * aspect))
    figure = Figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)
    FigureCanvasAgg(figure)
    ax = figure.add_axes((0.02, 0.02, 0.96, 0.96))
    # floor, walls and every sphere (one collection, shaded layers interleaved)
    # drawn as render3d draws them; each frame keeps the layers of its spheres
    collection = _draw_view(ax, scene, style, bool(shade))
    offsets = np.asarray(collection.get_offsets())
    layers = len(offsets) // packing.n
    sphere_of_item = np.repeat(scene.order, layers)   # deposition index, far to near
    per_item = {"offsets": offsets, "widths": collection.get_widths(),
                "heights": collection.get_heights(),
                "facecolor": np.asarray(collection.get_facecolor())}
    for name in ("edgecolor", "linewidth"):
        values = np.asarray(getattr(collection, "get_" + name)())
        if len(values) == len(offsets) and np.array_equal(
                values, np.tile(values[:layers], (packing.n,) + (1,) * (values.ndim - 1))):
            # the same for every sphere (outline on the rim layer only):
            # matplotlib cycles a property over the disks, set it once
            getattr(collection, "set_" + name)(values[:layers])
        elif len(values) == len(offsets):
            per_item[name] = values
    label = ax.text(0.01, 0.99, "", transform=ax.transAxes, va="top", fontsize=9)

    def draw(frame):
        shown = stops[frame + 1]
        keep = sphere_of_item < shown
        for name, values in per_item.items():
            if len(values) == len(offsets):    # one value per drawn disk
                values = values[keep]
            getattr(collection, "set_" + name)(values)
        label.set_text(f"N = {shown}")

    return figure, draw
