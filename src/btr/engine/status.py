"""The kernels' failure statuses as the exceptions the user sees (shared by
both engines; the growth statuses are handled by each engine itself)."""
from ..backend import codes
from ..errors import DepositionError


def raise_for_status(status, particle, extra, max_events):
    """Raise the :class:`~btr.errors.DepositionError` for a kernel's failure
    ``status`` about ``particle`` (``extra``: the code's detail)."""
    if status == codes.MAX_EVENTS:
        raise DepositionError(
            f"particle {particle} did not come to rest within {max_events} events")
    if status == codes.STUCK:
        raise DepositionError(
            f"particle {particle} stopped making progress after {extra} events "
            f"(please report this configuration)")
    if status == codes.OVERLAP:
        raise DepositionError(
            f"internal consistency check failed: particle {particle} would "
            f"overlap particle {extra}")
    if status == codes.TOO_MANY_CONTACTS:
        raise DepositionError(f"particle {particle}: more than {extra} simultaneous contacts")
    raise DepositionError(f"internal error: unknown kernel status {status}")
