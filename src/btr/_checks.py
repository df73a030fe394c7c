"""Small argument checks shared by the configuration classes."""
import math
import numbers

from .errors import ConfigurationError


def positive_finite(value, name):
    """``value`` as a float, or ConfigurationError unless it is finite and > 0."""
    number = finite(value, name)
    if number <= 0.0:
        raise ConfigurationError(f"{name} must be positive, got {value!r}")
    return number


def finite(value, name):
    """``value`` as a float, or ConfigurationError unless it is a finite real."""
    if isinstance(value, bool):
        raise ConfigurationError(f"{name} must be a number, got {value!r}")
    if not isinstance(value, numbers.Real):
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ConfigurationError(f"{name} must be a number, got {value!r}") from None
    number = float(value)
    if not math.isfinite(number):
        raise ConfigurationError(f"{name} must be finite, got {value!r}")
    return number


def count(value, name, minimum=0):
    """``value`` as an int >= minimum, or ConfigurationError (booleans are
    refused: ``record_paths=True`` is not a capacity)."""
    if isinstance(value, bool):
        raise ConfigurationError(f"{name} must be a whole number, got {value!r}")
    if not isinstance(value, numbers.Integral):
        if isinstance(value, numbers.Real) and float(value).is_integer():
            value = int(value)
        else:
            raise ConfigurationError(f"{name} must be a whole number, got {value!r}")
    if value < minimum:
        raise ConfigurationError(f"{name} must be at least {minimum}, got {value}")
    return int(value)
