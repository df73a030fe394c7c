"""What every analysis class shares: the "computed?" state, read-only result
properties that refuse to be read before :meth:`Analysis.compute`, and a
``repr`` with the configuration.

Example:
    >>> from btr.analysis import Contacts, NotComputedError
    >>> contacts = Contacts(tol=1e-6)
    >>> contacts
    Contacts(tol=1e-06, window=None) [not computed]
    >>> try:
    ...     contacts.mean
    ... except NotComputedError as error:
    ...     print(error)
    Contacts.mean is not available before compute(packing)
"""
import abc
import functools

from ..errors import BTRError


class NotComputedError(BTRError, RuntimeError):
    """A result of an analysis was read (or plotted) before ``compute()``."""


def result(method):
    """A read-only result property that raises :class:`NotComputedError`
    until the analysis has been computed. The docstring of ``method`` is the
    property's."""

    @functools.wraps(method)
    def getter(self):
        self._require(method.__name__)
        return method(self)

    return property(getter)


class Analysis(abc.ABC):
    """Base class of the analyses (freud style): the constructor takes the
    configuration, ``compute(packing)`` fills the results and returns
    ``self``, results are read-only properties (:func:`result`).

    Subclasses implement ``_compute(packing)`` and name in ``_config`` the
    attributes that make up their configuration (shown by ``repr``).
    """

    #: names of the configuration attributes, in the order of the constructor
    _config = ()
    _computed = False

    def compute(self, packing):
        """Analyse ``packing`` (a :class:`~btr.packing.Packing`); returns self.

        The results of an earlier call are dropped first, so that a failed
        call leaves the analysis not computed rather than half updated.
        """
        self._computed = False
        self._compute(packing)
        self._computed = True
        return self

    @abc.abstractmethod
    def _compute(self, packing):
        """Fill the results from ``packing`` (the subclass's work)."""

    @property
    def computed(self):
        """True once :meth:`compute` has succeeded."""
        return self._computed

    def _require(self, what):
        """Raise :class:`NotComputedError` naming ``what`` unless computed."""
        if not self._computed:
            raise NotComputedError(
                f"{type(self).__name__}.{what} is not available before compute(packing)")

    def __repr__(self):
        config = ", ".join(f"{name}={getattr(self, name)!r}" for name in self._config)
        state = "computed" if self._computed else "not computed"
        return f"{type(self).__name__}({config}) [{state}]"
