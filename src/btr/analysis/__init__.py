"""Analyses of packings, one class per analysis (freud style): configure in
the constructor, ``compute(packing)`` returns ``self``, results are read-only
properties, ``plot(ax=None)`` draws the result."""
from .contacts import Contacts
from .heap_shape import HeapShape
from .packing_fraction import PackingFraction
from .report import bulk_summary
from .segregation import Segregation, stripe_analysis
from .surface import SurfaceHeight
from .windows import bulk_window

__all__ = ["Contacts", "HeapShape", "PackingFraction", "Segregation", "SurfaceHeight",
           "bulk_summary", "bulk_window", "stripe_analysis"]
