"""Pictures of packings (matplotlib, Agg canvas; the pyplot state is not touched).

:func:`render` draws any packing: 2D packings as disks (:func:`render2d`),
3D packings as spheres through a camera, with vertical slices
(:func:`render3d`); :func:`movie` the growth of a packing.

>>> from btr.pictures import render, render2d, render3d
"""
from .movie import movie
from .picture import render
from .render2d import render2d
from .render3d import render3d

__all__ = ["movie", "render", "render2d", "render3d"]
