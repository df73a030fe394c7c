"""Pictures of packings (matplotlib, Agg canvas; the pyplot state is not touched).

:func:`render` draws 2D packings (disks), :func:`render3d` 3D packings
(spheres through a camera, and vertical slices), :func:`movie` the growth
of a 2D packing.

>>> from btr.pictures import render, render3d
"""
from .movie import movie
from .render2d import render
from .render3d import render3d

__all__ = ["movie", "render", "render3d"]
