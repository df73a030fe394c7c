"""The movie of a drum run: its snapshots (``btr drum --every M`` writes
them into ``OUT.snapshots/``) drawn one per frame, the drum turning, disks
coloured by radius, optionally with tracer particles (followed by their
``ids``) drawn in red.

3D drums are drawn along their axis: the spheres projected onto the x-z
plane, far ones first.
"""
import glob
import os

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from .._atomic import atomic_path
from .._checks import count
from ..errors import ConfigurationError
from .movie import movie_writer

TRACER_COLOR = "#d62728"


def snapshot_files(folder):
    """The snapshot files of a drum run in ``folder``, in step order."""
    files = sorted(glob.glob(os.path.join(os.fspath(folder), "step_*.npz")))
    if not files:
        raise ConfigurationError(f"{folder} holds no drum snapshots (step_*.npz)")
    return files


def drum_movie(folder, path, *, fps=12, tracers=0, width_px=800, seed=0):
    """Write the movie of the snapshots in ``folder`` to ``path``.

    Args:
        folder: the snapshot folder of a drum run.
        path: ``.gif`` (Pillow) or ``.mp4`` (ffmpeg); written atomically.
        fps: frames per second.
        tracers: number of tracer particles to follow (drawn in red, chosen
            at random from the first snapshot with ``seed``).
        width_px: width in pixels.

    Returns:
        the number of frames written.
    """
    from ..packing import load

    files = snapshot_files(folder)
    fps = count(fps, "fps", minimum=1)
    width_px = count(width_px, "width_px", minimum=64)
    tracers = count(tracers, "tracers")
    writer = movie_writer(path, fps)
    first = load(files[0])
    container = first.container.for_dim(first.dim)
    axis = container.rotation_axis()
    if axis is None:
        raise ConfigurationError(f"{files[0]} is not a drum packing")
    radius = container.radius
    rng = np.random.default_rng(seed)
    chosen = rng.choice(first.ids, size=min(tracers, first.n), replace=False) if tracers \
        else np.zeros(0, dtype=np.int64)
    low, high = float(first.radii.min()), float(first.radii.max())
    dpi = 100
    figure = Figure(figsize=(width_px / dpi, width_px / dpi), dpi=dpi)
    FigureCanvasAgg(figure)
    ax = figure.add_axes((0.01, 0.01, 0.98, 0.98))
    with atomic_path(path) as tmp, writer.saving(figure, tmp, dpi):
        for name in files:
            packing = first if name == files[0] else load(name)
            ax.clear()
            ax.set_xlim(axis[0] - 1.02 * radius, axis[0] + 1.02 * radius)
            ax.set_ylim(axis[1] - 1.02 * radius, axis[1] + 1.02 * radius)
            ax.set_aspect("equal")
            ax.set_axis_off()
            ax.add_patch(Circle(axis, radius, fill=False, color="0.2", lw=1.5))
            order = np.argsort(packing.positions[:, 1]) if packing.dim == 3 \
                else np.arange(packing.n)
            plane = packing.positions[order][:, [0, packing.dim - 1]]
            radii = packing.radii[order]
            values = (radii - low) / (high - low) if high > low else np.full(radii.size, 0.5)
            colors = colormaps["viridis"](0.15 + 0.7 * values)
            tracer = np.isin(packing.ids[order], chosen)
            colors[tracer] = (0.84, 0.15, 0.16, 1.0)
            ax.add_collection(EllipseCollection(
                2 * radii, 2 * radii, np.zeros(radii.size), units="xy", offsets=plane,
                offset_transform=ax.transData, facecolors=colors, linewidths=0))
            drum = packing.meta.get("drum", {})
            ax.text(0.01, 0.99, f"step {drum.get('steps', 0)}, "
                                f"{drum.get('angle', 0.0):.0f} degrees",
                    transform=ax.transAxes, va="top", fontsize=10)
            writer.grab_frame()
    return len(files)
