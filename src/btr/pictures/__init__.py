"""Pictures of packings (matplotlib, Agg canvas; the pyplot state is not touched).

>>> from btr.pictures import render
"""
from .movie import movie
from .render2d import render

__all__ = ["movie", "render"]
