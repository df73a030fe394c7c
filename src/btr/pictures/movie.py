"""Growth movies: the packing built particle by particle in deposition order."""
import os

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter, writers
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection
from matplotlib import colormaps
from matplotlib.figure import Figure

from .._atomic import atomic_path
from .._checks import count
from ..errors import ConfigurationError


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


def movie(packing, path, *, frames=60, fps=12, color_by="radius", width_px=800):
    """Write an animation of the packing growing in deposition order.

    Args:
        packing: a 2D :class:`~btr.packing.Packing`.
        path: ``.gif`` (Pillow) or ``.mp4`` (needs ffmpeg on the PATH).
        frames: number of frames; frame k shows the first ``N k / frames`` particles.
        fps: frames per second.
        color_by: ``"radius"`` or ``"order"``.
        width_px: width of the movie in pixels.

    Returns:
        the number of frames written.
    """
    if packing.dim != 2:
        raise ConfigurationError("movies are drawn for 2D packings")
    if packing.n == 0:
        raise ConfigurationError("the packing is empty")
    # no more frames than particles: frame k adds at least one particle
    frames = min(count(frames, "frames", minimum=1), packing.n)
    fps = count(fps, "fps", minimum=1)
    path = os.fspath(path)
    extension = os.path.splitext(path)[1].lower()
    if extension == ".gif":
        writer = PillowWriter(fps=fps)
    elif extension == ".mp4":
        if not writers.is_available("ffmpeg"):
            raise ConfigurationError("an .mp4 movie needs ffmpeg; write a .gif instead")
        writer = writers["ffmpeg"](fps=fps)
    else:
        raise ConfigurationError(f"a movie is .gif or .mp4, not {extension or 'no extension'!r}")
    positions, radii = packing.positions, packing.radii
    x0 = float((positions[:, 0] - radii).min())
    x1 = float((positions[:, 0] + radii).max())
    if packing.container.width is not None:
        x0, x1 = 0.0, float(packing.container.width)
    y1 = float((positions[:, 1] + radii).max())
    aspect = max(0.3, min(2.0, y1 / max(x1 - x0, 1e-300)))
    dpi = 100
    figure = Figure(figsize=(width_px / dpi, width_px * aspect / dpi), dpi=dpi)
    FigureCanvasAgg(figure)
    ax = figure.add_axes((0.02, 0.02, 0.96, 0.96))
    ax.set_xlim(x0, x1)
    ax.set_ylim(0.0, y1)
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.axhline(0.0, color="black", lw=1)
    colors = _colors(packing, color_by)
    stops = np.unique(np.round(np.linspace(0, packing.n, frames + 1)).astype(int))
    label = ax.text(0.01, 0.99, "", transform=ax.transAxes, va="top", fontsize=9)

    def draw(frame):
        lo, hi = stops[frame], stops[frame + 1]
        ax.add_collection(EllipseCollection(
            2 * radii[lo:hi], 2 * radii[lo:hi], np.zeros(hi - lo), units="xy",
            offsets=positions[lo:hi], offset_transform=ax.transData,
            facecolors=colors[lo:hi], linewidths=0))
        label.set_text(f"N = {hi}")
        return ()

    animation = FuncAnimation(figure, draw, frames=len(stops) - 1, blit=False, repeat=False)
    with atomic_path(path) as tmp:
        animation.save(tmp, writer=writer, dpi=dpi)
    return len(stops) - 1
