"""Exceptions of btr. The CLI turns every :class:`BTRError` into a one-line
message and a non-zero exit status."""


class BTRError(Exception):
    """Base class of the errors btr reports to its user."""


class ConfigurationError(BTRError, ValueError):
    """An invalid parameter (radius, count, container, source...)."""


class PackingFileError(BTRError):
    """A file that is not a readable btr packing."""


class DepositionError(BTRError, RuntimeError):
    """A particle could not be deposited (event bound exceeded, internal guard)."""
