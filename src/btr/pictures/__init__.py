"""Pictures of packings (matplotlib, Agg canvas; the pyplot state is not touched).

>>> from btr.pictures import render
"""
from .render2d import render

__all__ = ["render"]
