"""Analyses of packings, one class per analysis (freud style): configure in
the constructor, ``compute(packing)`` returns ``self``, results are read-only
properties, ``plot(ax=None)`` draws the result."""
from .contacts import Contacts
from .packing_fraction import PackingFraction
from .surface import SurfaceHeight
from .windows import bulk_window

__all__ = ["Contacts", "PackingFraction", "SurfaceHeight", "bulk_window"]
