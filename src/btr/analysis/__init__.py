"""Analyses of packings, one class per analysis (freud style): configure in
the constructor, ``compute(packing)`` returns ``self``, results are read-only
properties (reading one before ``compute`` raises :class:`NotComputedError`),
``plot(ax=None)`` draws the result. :func:`info` is the summary of
``btr info``, :func:`analyze` the report of ``btr analyze``."""
from ._base import Analysis, NotComputedError
from .contacts import Contacts
from .fractal import (BoxCountingDimension, CorrelationDimension, FragmentSizes,
                      Relaxation)
from .heap_shape import HeapShape
from .packing_fraction import PackingFraction
from .report import BULK_MARGIN_DIAMETERS, analyze, bulk_summary, plot_report
from .segregation import Segregation, stripe_analysis
from .summary import info
from .surface import SurfaceHeight
from .windows import bulk_window

__all__ = ["Analysis", "BULK_MARGIN_DIAMETERS", "BoxCountingDimension", "Contacts",
           "CorrelationDimension", "FragmentSizes", "HeapShape", "NotComputedError",
           "PackingFraction", "Relaxation", "Segregation", "SurfaceHeight", "analyze",
           "bulk_summary", "bulk_window", "info", "plot_report", "stripe_analysis"]
