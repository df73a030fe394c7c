"""Dynamic BTR: granular flow in a slowly rotating drum (paper, Sec. 6).

A step of the drum (Fig. 12 of the paper):

1. every centre turns with the drum by the step angle about its axis;
2. every centre is lifted by a constant (default: a tenth of the drum's
   radius);
3. the particles are redeposited one after the other, each falling
   vertically from its lifted position onto the wall and the particles
   already redeposited in this step, and rolling as usual.

Where a particle starts (``lift``), in 2D and 3D alike. Each particle
starts at its lifted place and moves from there by the rule (falls, rolls,
comes to rest); a start that overlaps a particle already redeposited is
raised to the first clear height above it on its vertical, and a start
above the top of the drum enters at the top, as from above. With the
paper's lift (a tenth of the drum's radius) every particle starts above
those already redeposited on its vertical, so it lands on the first one
below, as if dropped from above the drum; a larger lift gives the same
packing. The default is no lift: each particle starts where the rotation
put it. Only then can a particle that rests below the equator of a
neighbour (a side contact above its centre) come back to the same place:
dropped from above, it lands on that neighbour, rolls off it at its
equator and ends elsewhere, so the paper's lift makes a drum creep even
when it does not turn (measured: README). Each step counts the particles
whose start lay below a particle already redeposited on their vertical
(``lift_short``: where the paper's rule, taken literally, would start a
particle inside the bed).

A particle whose vertical is full up to the drum wall (at the side where
the turned bed stands against the wall) enters at the nearest abscissa
towards the axis where it fits.

The order of step 3 (``order``):

* ``"height"`` -- the paper's: by increasing height after the lift, ties by
  index. A particle can rest on a neighbour whose centre is higher than its
  own (a side contact); in height order it is redeposited before that
  neighbour and may roll away, so the bed creeps even when the drum does
  not turn.
* ``"supports"`` (the default) -- never before the particles that supported
  it after the previous step (its two supports, three in 3D), the lowest
  first among those that are free (a topological order keyed by height). A
  step with no rotation then leaves the packing as it was (with starts in
  place, the default lift): each particle starts where it was, its supports
  are back, and it is stable at once. (Waiting also for every other contact
  with an earlier particle changed nothing in runs of 3000 and 20000 disks,
  and costs a neighbour search per step.)

The packing after a step keeps its particles in the order of their last
redeposition (supports before what they carry) with their identities in
``ids``.

Example:
    >>> import btr
    >>> from btr.applications.drum import RotatingDrum
    >>> drum = RotatingDrum(300, btr.Monodisperse(0.5), fill=0.5, seed=2)
    >>> drum.run(3).step
    3
    >>> btr.validate(drum.packing).ok
    True
"""
import contextlib
import math

import numpy as np

from .._checks import count, finite, positive_finite
from ..backend.drum import (lift_shortfall, support_order, turned_heights, turned_horizontal,
                           turned_start_heights)
from ..backend.tolerances import TOL_CONTACT
from ..containers import Drum
from ..engine.operations import DEFAULT_MAX_EVENTS, Deposit, Operation, ParticleState
from ..engine.redeposit import redeposit
from ..engine.simulation import Simulation
from ..errors import ConfigurationError
from ..sizes import SizeDistribution
from ..sources import CrossSectionRain

#: the paper's step: 100 steps per revolution
DEFAULT_STEP_ANGLE_DEG = 3.6
#: the paper's lift, in drum radii (``lift=PAPER_LIFT_IN_RADII * radius``)
PAPER_LIFT_IN_RADII = 0.1
#: the bulk packing fraction of the BTR rule (2D disks, 3D spheres), used to
#: size a drum from a fill fraction
BULK_FRACTION = {2: 0.81, 3: 0.58}
ORDERS = ("height", "supports")
#: a particle "flows" in a step when it moves more than this fraction of its
#: radius away from where the rigid rotation took it
FLOW_THRESHOLD = 0.1
#: stream of the engine seeds of the drum steps (0 and 1 are the operations')
_DRUM_STREAM = 2


def drum_for_fill(radii, fill, dim=2, depth=None):
    """The drum that ``radii`` fill to the fraction ``fill`` of its
    cross-section, at the bulk packing fraction of the rule
    (:data:`BULK_FRACTION`).

    Args:
        radii: ``(N,)`` radii of all particles.
        fill: fraction of the drum's cross-section the bed fills, in (0, 1].
        dim: 2 (disks) or 3 (spheres).
        depth: 3D: the period along the axis; None: twice the radius.

    Returns:
        a :class:`~btr.containers.Drum`.
    """
    fill = finite(fill, "fill fraction")
    if not 0.0 < fill <= 1.0:
        raise ConfigurationError(f"the fill fraction must lie in (0, 1], got {fill:g}")
    radii = np.asarray(radii, dtype=float)
    phi = BULK_FRACTION[dim]
    if dim == 2:
        area = math.pi * float(np.sum(radii ** 2))
        radius = math.sqrt(area / (phi * fill * math.pi))
        return Drum(radius)
    volume = 4.0 / 3.0 * math.pi * float(np.sum(radii ** 3))
    if depth is None:
        # V = phi fill pi R^2 (2 R)
        radius = (volume / (2.0 * math.pi * phi * fill)) ** (1.0 / 3.0)
        return Drum(radius, 2.0 * radius)
    depth = positive_finite(depth, "drum depth")
    return Drum(math.sqrt(volume / (phi * fill * math.pi * depth)), depth)


def filled_fraction(radii, drum, dim=2):
    """The fraction of the drum's cross-section ``radii`` fill at the rule's
    bulk packing fraction (the inverse of :func:`drum_for_fill`)."""
    radii = np.asarray(radii, dtype=float)
    drum = drum.for_dim(dim)
    if dim == 2:
        return float(np.sum(radii ** 2)) / (BULK_FRACTION[2] * drum.radius ** 2)
    volume = 4.0 / 3.0 * math.pi * float(np.sum(radii ** 3))
    depth = float(drum.periods(3)[1])
    return volume / (BULK_FRACTION[3] * math.pi * drum.radius ** 2 * depth)


def rotate(positions, axis, angle):
    """Centres ``positions`` (N, d) turned by ``angle`` (radians,
    counter-clockwise seen with x to the right and the vertical up) about the
    horizontal ``axis`` (x, height); a new array."""
    out = np.array(positions, dtype=float)
    dx = out[:, 0] - axis[0]
    dz = out[:, -1] - axis[1]
    cos, sin = math.cos(angle), math.sin(angle)
    out[:, 0] = axis[0] + cos * dx - sin * dz
    out[:, -1] = axis[1] + sin * dx + cos * dz
    return out


class DrumRotation(Operation):
    """``steps`` steps of the rotating drum (turn, lift, redeposit).

    Args:
        steps: number of steps (>= 0).
        step_angle: the drum's rotation per step (degrees, finite; 0 allowed).
        lift: the lift of every centre before the redeposition (length
            units, >= 0); None or 0: none, each particle starts where the
            rotation put it (module docstring); the paper lifts by a tenth
            of the drum's radius.
        order: ``"supports"`` or ``"height"`` (module docstring).
        first_step: the number of drum steps before these (it keys the
            engine's random draws, so a run continued from a file gives the
            same packing as the run in one go).
        max_events: bound on the falls and rolls of one particle per step.
        progress: show a progress bar (not recorded).
        observer: called after each step as ``observer(step, state, record)``
            with the drum's step count, the new
            :class:`~btr.engine.operations.ParticleState` and the step's
            record (a dict; not recorded).
    """

    name = "drum_rotation"
    runtime_options = ("progress", "observer")

    def __init__(self, steps, step_angle=DEFAULT_STEP_ANGLE_DEG, lift=None, order="supports",
                 first_step=0, max_events=DEFAULT_MAX_EVENTS, progress=False, observer=None):
        self.steps = count(steps, "step count")
        self.step_angle = finite(step_angle, "step angle")
        self.lift = None if lift is None else finite(lift, "lift")
        if self.lift is not None and self.lift < 0:
            raise ConfigurationError(f"the lift must not be negative, got {self.lift:g}")
        if order not in ORDERS:
            raise ConfigurationError(f"order must be one of {', '.join(ORDERS)}, got {order!r}")
        self.order = order
        self.first_step = count(first_step, "first step")
        self.max_events = count(max_events, "max_events", minimum=1)
        self.progress = bool(progress)
        self.observer = observer

    def to_dict(self):
        return {"name": self.name, "steps": self.steps, "step_angle": self.step_angle,
                "lift": self.lift, "order": self.order, "first_step": self.first_step,
                "max_events": self.max_events}

    @classmethod
    def _from_parameters(cls, data, **options):
        return cls(data["steps"], data["step_angle"], data["lift"], data["order"],
                   data["first_step"], data.get("max_events", DEFAULT_MAX_EVENTS), **options)

    def merge(self, later):
        if not isinstance(later, DrumRotation):
            return None
        same = (self.step_angle, self.lift, self.order, self.max_events) == \
            (later.step_angle, later.lift, later.order, later.max_events)
        if not same or later.first_step != self.first_step + self.steps:
            return None
        return DrumRotation(self.steps + later.steps, self.step_angle, self.lift, self.order,
                            self.first_step, self.max_events)

    def apply(self, simulation):
        container = simulation.container
        axis = container.rotation_axis()
        if axis is None:
            raise ConfigurationError(f"{container!r} does not turn: a drum rotation needs a drum")
        state = simulation.state
        if state.bodies is not None:
            raise ConfigurationError("the drum moves single particles, not rigid clusters")
        lift = 0.0 if self.lift is None else self.lift
        # the engine of the last deposit (the fill's) describes particles the
        # steps move: let its grid and coverage go (16 bytes a particle)
        simulation.last_engine = None
        done = DrumRotation(self.steps, self.step_angle, lift, self.order, self.first_step,
                            self.max_events)
        with _steps_bar(self.steps, self.progress) as advance:
            for k in range(self.steps):
                step = self.first_step + k
                seed = np.random.SeedSequence(
                    [simulation.seed, _DRUM_STREAM, step]).generate_state(1, dtype=np.uint64)[0]
                state, record = drum_step(state, container, simulation.dim,
                                          math.radians(self.step_angle), lift, self.order, seed,
                                          self.max_events)
                # each step is a state of its own: a packing taken after a
                # step (by the observer) stays as it is
                simulation.replace_state(state)
                record["step"] = step + 1
                if self.observer is not None:
                    self.observer(step + 1, state, record)
                advance()
        return done


def drum_step(state, container, dim, angle, lift, order, seed, max_events):
    """One step of the drum on ``state``: turn by ``angle`` (radians), lift by
    ``lift``, redeposit in ``order``.

    Returns:
        ``(new state, record)``, the record a dict with ``events``,
        ``lift_short`` (particles whose lifted start lay below a particle
        redeposited before them on their vertical), ``flowing`` (particles
        that moved more than :data:`FLOW_THRESHOLD` radii away from the
        rigid rotation) and ``max_shift`` (the largest such displacement, in
        radii).

    Memory: the old state stays whole (the simulation holds it until the
    step is done, and keeps it if the step fails: 49 bytes a disk in 2D),
    and the step builds besides only what the engine needs, about 100 bytes
    a disk in 2D at its peak: the order, the new radii, the starts (x and
    height, fitted into the drum), the new positions and supports, the
    engine's coverage masks and hash grid, and its surface columns (32 bytes
    a disk in the surface set). There is no turned copy of the positions:
    the kernels turn one coordinate at a time, and the rigid rotation for
    the record is taken again in blocks.
    """
    n = state.n
    axis = container.rotation_axis()
    axis_x, axis_z = float(axis[0]), float(axis[1])
    cos, sin = math.cos(angle), math.sin(angle)
    # keyed by the turned heights: the same order as after the lift, without
    # the rounding of the sum (which could merge two heights into a tie)
    heights = turned_heights(state.positions, axis_x, axis_z, cos, sin)
    if order == "supports":
        sequence = support_order(heights, state.supports)
    else:
        sequence = np.lexsort((np.arange(n), heights)).astype(np.int32)
    del heights
    radii = state.radii[sequence]
    # each particle starts at its lifted place (the kernel raises a start
    # that overlaps a particle already back to the first clear height above,
    # and lets one above the top of the drum enter at the top), entering
    # where it fits into the drum; the turned abscissae themselves are taken
    # again for the lift check (not kept beside the fitted ones)
    heights = turned_start_heights(state.positions, sequence, axis_x, axis_z, cos, sin,
                                   float(lift))
    insert = turned_horizontal(state.positions, sequence, axis_x, axis_z, cos, sin)
    insert = container.fit(insert.reshape(n) if dim == 2 else insert, radii, dim)
    positions, supports, surface, events = redeposit(container, radii, insert, seed,
                                                     max_events, dim, heights, fitted=True)
    del insert
    record = {"events": int(events)}
    if n:
        periods = container.periods(dim)
        period = float(periods[1]) if dim == 3 else 0.0
        horizontal = turned_horizontal(state.positions, sequence, axis_x, axis_z, cos, sin)
        short = lift_shortfall(horizontal, heights, positions, radii, dim - 1,
                               2.0 * float(radii.max()), period, TOL_CONTACT)
        del horizontal, heights
        flowing, max_shift = _flow(state.positions, sequence, positions, radii, axis, angle)
        record.update(lift_short=int(short.sum()), flowing=flowing, max_shift=max_shift)
    else:
        record.update(lift_short=0, flowing=0, max_shift=0.0)
    # the order is int32 (4 bytes a disk less while the engine runs)
    ids = sequence.astype(np.int64) if state.ids is None else state.ids[sequence]
    probe = float(radii.min()) if (n and dim == 3) else None
    new = ParticleState(positions, radii, supports, None, None, surface, probe, ids=ids)
    return new, record


#: rows per block of :func:`_flow` (a block's temporaries: about 1 MB)
_FLOW_BLOCK = 1 << 14


def _flow(old_positions, sequence, positions, radii, axis, angle):
    """The flowing count and the largest shift of a step (:func:`drum_step`'s
    record): the shifts from the rigid rotation, ``|positions[k] -
    rotate(old_positions[sequence[k]])| / radii[k]``, taken in blocks of rows
    (the same numbers as all at once, without (N, d) temporaries)."""
    flowing = 0
    max_shift = -math.inf
    for first in range(0, sequence.shape[0], _FLOW_BLOCK):
        rows = slice(first, first + _FLOW_BLOCK)
        turned = rotate(old_positions[sequence[rows]], axis, angle)
        shift = np.linalg.norm(positions[rows] - turned, axis=1) / radii[rows]
        flowing += int(np.sum(shift > FLOW_THRESHOLD))
        max_shift = max(max_shift, float(shift.max()))
    return flowing, max_shift


class RotatingDrum:
    """A partially filled drum turning slowly: the initial fill, then steps
    of dynamic BTR (:class:`DrumRotation`), with observers.

    The fill rains the particles in at the abscissae of points uniform over
    the drum's cross-section (:class:`~btr.sources.CrossSectionRain`).

    Args:
        n: number of particles (ignored when continuing ``packing``).
        sizes: a :class:`~btr.sizes.SizeDistribution`.
        drum: a :class:`~btr.containers.Drum`; None: sized by ``fill``.
        fill: the fraction of the cross-section the bed fills (used when
            ``drum`` is None; default 0.5), at the bulk fraction of the rule.
        dim: 2 (disks in a circle) or 3 (spheres in a cylinder, periodic
            along its axis).
        depth: 3D: the period along the axis (with ``fill``; default twice
            the radius).
        step_angle: degrees per step (default 3.6: 100 steps per revolution).
        lift: lift per step (length units); None: 0, each particle starts
            where the rotation put it (the paper: a tenth of the radius).
        order: ``"supports"`` (default) or ``"height"``.
        seed: integer seed.
        packing: a drum packing (from a previous run) to continue, without a
            new fill.
        max_events: bound on the falls and rolls of one particle per deposit.

    Attributes:
        records: one dict per step run by this object (step, events,
            lift_short, flowing, max_shift).
    """

    def __init__(self, n=0, sizes=None, drum=None, fill=0.5, dim=2, depth=None,
                 step_angle=DEFAULT_STEP_ANGLE_DEG, lift=None, order="supports", seed=0,
                 packing=None, max_events=DEFAULT_MAX_EVENTS, progress=False):
        self.step_angle = finite(step_angle, "step angle")
        self.lift = lift
        self.order = order
        self.max_events = max_events
        self.records = []
        self._observers = []
        DrumRotation(0, step_angle, lift, order, max_events=max_events)  # check the options
        if packing is not None:
            if packing.container.rotation_axis() is None:
                raise ConfigurationError("the packing was not made in a drum")
            if packing.n_bodies != packing.n:
                raise ConfigurationError("the drum moves single particles, not rigid clusters")
            self.simulation = Simulation(packing.container, seed=packing.meta.get("seed", seed),
                                         packing=packing, dim=packing.dim)
            self._first_step = int(packing.meta.get("drum", {}).get("steps", 0))
            self._angle_before = float(packing.meta.get("drum", {}).get("angle", 0.0))
            return
        n = count(n, "particle count")
        if not isinstance(sizes, SizeDistribution):
            raise ConfigurationError(f"not a size distribution: {sizes!r}")
        if dim not in (2, 3):
            raise ConfigurationError(f"dim must be 2 or 3, got {dim!r}")
        seed = count(seed, "seed")
        sizes = sizes.for_dim(dim)  # the law the fill draws (EqualMassPerRadius: by dimension)
        if drum is None:
            radii = sizes.sample(n, _fill_rng(seed))
            drum = drum_for_fill(radii, fill, dim, depth)
        elif not isinstance(drum, Drum):
            raise ConfigurationError(f"not a drum: {drum!r}")
        else:
            radii = sizes.sample(n, _fill_rng(seed))
            if n:
                drum.for_dim(dim).check_radius(float(radii.max()), dim)
            if filled_fraction(radii, drum, dim) > 1.0:
                raise ConfigurationError(
                    f"{n} particles do not fit into {drum.for_dim(dim)!r} (they would fill "
                    f"{filled_fraction(radii, drum, dim):.2f} of it at the bulk fraction "
                    f"{BULK_FRACTION[dim]})")
        self.simulation = Simulation(drum, seed=seed, dim=dim)
        self.simulation.container.check_radius(float(radii.max()) if n else 0.0, dim)
        del radii  # the deposit draws the same radii again
        self.simulation.apply(Deposit(n, sizes, CrossSectionRain(), max_events=max_events,
                                      progress=progress))
        self._first_step = 0
        self._angle_before = 0.0

    @property
    def drum(self):
        """The :class:`~btr.containers.Drum`."""
        return self.simulation.container

    @property
    def dim(self):
        return self.simulation.dim

    @property
    def step(self):
        """Number of drum steps so far (including those of a continued run)."""
        return self._first_step + sum(op.steps for op in self._rotations())

    @property
    def angle(self):
        """The drum's total rotation so far (degrees)."""
        return self._angle_before + sum(op.steps * op.step_angle for op in self._rotations())

    def _rotations(self):
        return [op for op in self.simulation.operations if isinstance(op, DrumRotation)]

    def attach(self, observer):
        """Call ``observer(drum, record)`` after every step (the packing of
        that step is :attr:`packing`). Returns self."""
        self._observers.append(observer)
        return self

    def run(self, steps, progress=False):
        """Turn the drum by ``steps`` steps. Returns self.

        Each step is applied as an operation of its own, which the
        simulation merges into one record; so after every step (when the
        observers run) :attr:`packing` is complete and replayable.
        """
        steps = count(steps, "step count")
        records = []

        def keep(step, state, record):
            records.append(record)

        with _steps_bar(steps, progress) as advance:
            for _ in range(steps):
                self.simulation.apply(DrumRotation(1, self.step_angle, self.lift, self.order,
                                                   first_step=self.step,
                                                   max_events=self.max_events,
                                                   observer=keep))
                self.records.append(records[-1])
                for observer in self._observers:
                    observer(self, records[-1])
                advance()
        return self

    @property
    def packing(self):
        """The packing after the last step, with the drum's step count and
        total angle in ``meta["drum"]``."""
        packing = self.simulation.packing
        meta = packing.meta
        meta["drum"] = {"steps": self.step, "angle": self.angle}
        # the surface flags stay lazy (in 3D they are computed when asked for)
        return type(packing)(packing.positions, packing.radii, packing.supports, meta,
                             lambda: packing.surface, initial=packing.initial,
                             ids=packing.stored_ids)


@contextlib.contextmanager
def _steps_bar(total, show):
    """A progress bar over ``total`` drum steps on standard error (tqdm) when
    ``show``; yields the function that advances it by one step."""
    if not (show and total):
        yield lambda: None
        return
    from tqdm import tqdm

    with tqdm(total=total, unit="step", desc="rotating", leave=False) as bar:
        yield lambda: bar.update(1)


def _fill_rng(seed):
    """The generator the fill's deposit draws its radii from (operation 0,
    stream 0 of :meth:`Simulation.seed_sequence`): the drum is sized for
    exactly the radii it will hold."""
    return np.random.default_rng(np.random.SeedSequence([seed, 0, 0]))
