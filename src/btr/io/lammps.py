"""Hand btr packings to LAMMPS (DEM) and back, through LAMMPS's Python module.

The ``lammps`` package (PyPI: ``pip install "lammps[mpi]"``, or btr's
``dem`` extra) is imported lazily, on the first call that needs it: the
rest of btr never depends on LAMMPS. Its wheel links ``libmpi.so.12`` from
the ``mpich`` wheel, which is not on the library path of a virtual
environment; :func:`import_lammps` loads that library first (as the
wheel's own ``lmp`` launcher does through ``LD_LIBRARY_PATH``), so no
environment variable is needed.

The contact model is the one of ``examples/lammps/settle.in``: Hertz
normal contacts from the material (``hertz/material``: Young's modulus
:data:`YOUNG`, Poisson ratio :data:`POISSON`, Tsuji damping for a
restitution coefficient :data:`RESTITUTION`), Mindlin tangential contacts
with Coulomb friction ``mu`` (0.5 unless told), the same against the floor
and walls (``fix wall/gran``), gravity 1 along the packing's vertical and
``fix nve/sphere``. Units are LAMMPS's ``lj``: lengths as in the packing,
density 1 and g = 1, so that a sphere of diameter 1 has mass pi/6 and the
time unit is sqrt(d/g). With E = 10^6 the Hertz overlap under the weight of
20 layers of spheres of diameter 1 is about 10^-3 radius, and the
timestep :data:`TIMESTEP` is about a fifth of the Rayleigh time.

2D packings run as LAMMPS 2D (``dimension 2``, ``fix enforce2d``, gravity
along -y): the particles are spheres whose centres stay in a plane, with
the mass LAMMPS gives them from the file's density.

>>> model = contact_model(0.5)
>>> model.split()[:2]
['hertz/material', '1000000.0']
"""
import ctypes
import dataclasses
import os
import sys
import tempfile
import time

import numpy as np

from .._checks import count, positive_finite
from ..errors import ConfigurationError

#: Young's modulus of the particles and walls (lj units: mass / (length * time^2))
YOUNG = 1.0e6
#: Poisson ratio
POISSON = 0.3
#: coefficient of restitution (Tsuji damping)
RESTITUTION = 0.5
#: tangential damping relative to the normal damping (``mindlin`` x_gamma_t)
TANGENTIAL_DAMPING = 1.0
#: timestep (lj time units)
TIMESTEP = 5.0e-4
#: rolling resistance (``rolling sds``, only where asked for): stiffness and damping
ROLLING_STIFFNESS = 1000.0
ROLLING_DAMPING = 100.0
#: neighbour-list skin, in largest diameters
SKIN_DIAMETERS = 0.3
#: the total translational and rotational kinetic energies, and the thermo output
KINETIC_COMPUTES = ["compute btrke all ke", "compute btrerot all erotate/sphere",
                    "thermo_style custom step atoms c_btrke c_btrerot"]


def _preload_mpi():
    """Load the MPI library of the ``mpich`` wheel globally (RTLD_GLOBAL), so
    that ``liblammps.so`` finds its ``libmpi.so.12``; nothing when it is not
    installed or already found."""
    candidates = []
    try:
        from importlib import metadata

        candidates += [str(entry.locate()) for entry in metadata.files("mpich") or ()
                       if os.path.basename(str(entry)) == "libmpi.so.12"]
    except Exception:  # noqa: BLE001 - no mpich wheel: the system's MPI, if any
        pass
    candidates.append(os.path.join(sys.prefix, "lib", "libmpi.so.12"))
    for candidate in candidates:
        if os.path.exists(candidate):
            try:
                ctypes.CDLL(candidate, mode=ctypes.RTLD_GLOBAL)
                return
            except OSError:
                continue


_LAMMPS = None


def import_lammps():
    """The ``lammps`` module, ready to start LAMMPS (the MPI library loaded).

    Raises:
        ImportError: LAMMPS cannot be imported or started, with the reason
            (the message says how to install it).
    """
    global _LAMMPS
    if _LAMMPS is not None:
        return _LAMMPS
    try:
        import lammps
    except ImportError as error:
        raise ImportError(f"the lammps module is not installed ({error}); "
                          'pip install "lammps[mpi]"') from None
    _preload_mpi()
    try:
        instance = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    except Exception as error:  # noqa: BLE001 - the shared library did not load
        raise ImportError(f"LAMMPS does not start: {error}") from None
    try:
        missing = [style for category, style in (("pair", "granular"), ("fix", "wall/gran"),
                                                 ("fix", "pour"), ("fix", "nve/sphere"))
                   if not instance.has_style(category, style)]
    finally:
        instance.close()
    if missing:
        raise ImportError(f"this LAMMPS lacks the GRANULAR package ({', '.join(missing)})")
    _LAMMPS = lammps
    return lammps


def lammps_available():
    """``(True, "")`` when LAMMPS can run, else ``(False, reason)``."""
    try:
        import_lammps()
    except ImportError as error:
        return False, str(error)
    return True, ""


def read_data_notes(path):
    """The run notes in the comment lines of a data file written by
    :func:`btr.io.export.write_lammps_data`.

    Returns:
        dict with ``dimension`` (int), ``boundary`` (three words),
        ``gravity`` (three floats), ``walls`` (list of wall arguments),
        ``types`` (list of ``(lo, hi)`` radii per type) and ``density``.
    """
    notes = {"walls": [], "types": []}
    with open(path) as stream:
        stream.readline()  # the title
        for line in stream:
            if not line.startswith("#"):
                if line.strip():
                    break
                continue
            key, _, rest = line[1:].strip().partition(" ")
            if key == "dimension":
                notes["dimension"] = int(rest.split()[0])
            elif key == "boundary":
                notes["boundary"] = rest.split()
            elif key == "gravity":
                notes["gravity"] = [float(v) for v in rest.split()]
            elif key == "wall":
                notes["walls"].append(rest)
            elif key == "type":
                words = rest.split()
                radii = [float(words[2]), float(words[4] if len(words) > 4 else words[2])]
                notes["types"].append(tuple(radii))
            elif key == "density":
                notes["density"] = float(rest)
    if "dimension" not in notes or "boundary" not in notes:
        raise ConfigurationError(f"{path}: not a btr LAMMPS data file (no run notes)")
    return notes


def contact_model(friction, young=YOUNG, poisson=POISSON, restitution=RESTITUTION,
                  rolling=None):
    """The granular model words of ``pair_coeff`` and ``fix wall/gran``:
    Hertz from the material, Tsuji damping, Mindlin tangential contacts with
    friction coefficient ``friction``; ``rolling``, if given, is a rolling
    resistance coefficient mu_r, with LAMMPS's ``rolling sds`` model
    (stiffness :data:`ROLLING_STIFFNESS`, damping :data:`ROLLING_DAMPING`).
    Without it (the default) spheres roll freely, as in the settling
    tests."""
    friction = float(friction)
    if not friction >= 0 or not np.isfinite(friction):
        raise ConfigurationError(f"friction must be >= 0, got {friction!r}")
    young = positive_finite(young, "Young modulus")
    restitution = positive_finite(restitution, "restitution")
    # repr: the shortest text that reads back as the same double
    return (f"hertz/material {young!r} {restitution!r} {float(poisson)!r} "
            f"tangential mindlin NULL {TANGENTIAL_DAMPING!r} {friction!r} damping tsuji"
            + ("" if rolling is None else
               f" rolling sds {ROLLING_STIFFNESS!r} {ROLLING_DAMPING!r} {float(rolling)!r}"))


def setup_commands(data_path, friction=0.5, timestep=TIMESTEP, gravity=1.0, rolling=None):
    """LAMMPS commands that read a btr data file and set up the settling:
    the box and boundary of the file's notes, the granular pair style, the
    floor and walls of the container (``fix wall/gran``; a drum's cylinder
    with ``fix wall/gran/region``), gravity, ``fix nve/sphere`` (and ``fix
    enforce2d`` in 2D); ``rolling`` as in :func:`contact_model`. A list of
    strings for ``lammps.commands_list``."""
    notes = read_data_notes(data_path)
    dim = notes["dimension"]
    model = contact_model(friction, rolling=rolling)
    rmax = max(hi for _, hi in notes["types"]) if notes["types"] else 0.5
    gx, gy, gz = notes.get("gravity", [0.0, 0.0, -1.0])
    commands = ["units lj", f"dimension {dim}", "atom_style sphere",
                "boundary " + " ".join(notes["boundary"]), "comm_modify vel yes",
                f"read_data {data_path}",
                f"neighbor {SKIN_DIAMETERS * 2.0 * rmax:.17g} bin",
                "neigh_modify delay 0 every 1 check yes",
                "pair_style granular", f"pair_coeff * * {model}",
                f"timestep {positive_finite(timestep, 'timestep'):.17g}",
                f"fix gravity all gravity {float(gravity):.17g} vector {gx:g} {gy:g} {gz:g}",
                "fix integrate all nve/sphere"]
    for k, wall in enumerate(notes["walls"]):
        if wall.startswith("region "):
            commands += [f"region btrwall{k} {wall[len('region '):]}",
                         f"fix wall{k} all wall/gran/region granular {model} region btrwall{k}"]
        else:
            commands.append(f"fix wall{k} all wall/gran granular {model} {wall}")
    if dim == 2:
        commands.append("fix flat all enforce2d")
    commands += KINETIC_COMPUTES + ["thermo 1000"]
    return commands


@dataclasses.dataclass(frozen=True)
class Settling:
    """What a LAMMPS settling of a packing gave.

    Attributes:
        initial: ``(N, d)`` centres handed to LAMMPS (the packing's), btr axes.
        final: ``(N, d)`` centres after the run, same order and axes
            (periodic axes unwrapped to the minimum image of ``initial``).
        radii: ``(N,)`` radii as LAMMPS had them after the run.
        atoms: the number of atoms LAMMPS had after the run.
        steps: timesteps run.
        kinetic: translational plus rotational kinetic energy per particle
            after the run (lj units).
        seconds: wall-clock time of the LAMMPS run (setup included).
        cpu_seconds: CPU time of this process during the run (the honest
            cost on a shared machine).
    """

    initial: np.ndarray
    final: np.ndarray
    radii: np.ndarray
    atoms: int
    steps: int
    kinetic: float
    seconds: float
    cpu_seconds: float

    @property
    def displacement(self):
        """``(N,)`` distance each centre moved."""
        return np.linalg.norm(self.final - self.initial, axis=1)


def _atoms(instance, dim):
    """(ids, centres (n, 3), radii) of the atoms on this process, by id."""
    ids = np.array(instance.numpy.extract_atom("id"), dtype=np.int64).ravel()
    n = ids.size
    x = np.array(instance.numpy.extract_atom("x"))[:n].reshape(n, 3)
    radius = np.array(instance.numpy.extract_atom("radius"))[:n].ravel()
    order = np.argsort(ids, kind="stable")
    return ids[order], x[order], radius[order]


def _kinetic(instance, n):
    """Translational plus rotational kinetic energy per particle (the
    computes ``btrke`` and ``btrerot`` of the setup, totals over all atoms)."""
    from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR

    total = sum(float(instance.numpy.extract_compute(name, LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR))
                for name in ("btrke", "btrerot"))
    return total / max(n, 1)


def settle(packing, steps=20000, friction=0.5, timestep=TIMESTEP, types="one", workdir=None,
           log=None, rolling=None):
    """Hand ``packing`` to LAMMPS and let it settle under gravity.

    Writes the packing as a LAMMPS data file (:func:`btr.io.export.
    write_lammps_data`) to ``workdir`` (a temporary folder by default),
    runs :func:`setup_commands` and ``steps`` timesteps in this process, and
    reads the atoms back.

    Args:
        packing: the packing (2D or 3D, any container).
        steps: timesteps to run (>= 0).
        friction: Coulomb friction coefficient of all contacts.
        timestep: lj time units.
        types: ``"one"`` or ``"radius"`` (as in the data file).
        workdir: folder for the data file (kept) or None (removed).
        log: LAMMPS log file, or None for none.
        rolling: rolling resistance coefficient (:func:`contact_model`), or
            None for free rolling.

    Returns:
        :class:`Settling`.

    Raises:
        ImportError: LAMMPS is not available (see :func:`import_lammps`).
    """
    from .export import write_lammps_data

    lammps = import_lammps()
    steps = count(steps, "steps")
    dim = packing.dim
    with tempfile.TemporaryDirectory() as scratch:
        folder = scratch if workdir is None else os.fspath(workdir)
        data = os.path.join(folder, "packing.data")
        write_lammps_data(packing, data, types=types)
        start, cpu = time.perf_counter(), time.process_time()
        instance = lammps.lammps(cmdargs=["-log", log or "none", "-screen", "none", "-nocite"])
        try:
            instance.commands_list(setup_commands(data, friction, timestep, rolling=rolling))
            instance.command(f"run {steps}")
            kinetic = _kinetic(instance, packing.n)
            ids, x, radius = _atoms(instance, dim)
            atoms = int(instance.get_natoms())
        finally:
            instance.close()
        seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    initial = np.asarray(packing.positions, dtype=float)
    final = np.full(initial.shape, np.nan)
    radii = np.full(packing.n, np.nan)
    # atom id - 1 is the particle's identity: map back to rows
    row_of = np.empty(int(packing.ids.max()) + 1 if packing.n else 0, dtype=np.int64)
    row_of[packing.ids] = np.arange(packing.n)
    rows = row_of[ids - 1]
    final[rows] = x[:, :dim]
    radii[rows] = radius
    periods = packing.container.for_dim(dim).periods(dim)
    for axis, period in enumerate(periods):
        if period > 0:
            delta = final[:, axis] - initial[:, axis]
            final[:, axis] -= period * np.round(delta / period)
    return Settling(initial, final, radii, atoms, steps, kinetic, seconds, cpu)


@dataclasses.dataclass(frozen=True)
class Pour:
    """A LAMMPS pour-and-settle run (:func:`pour`).

    Attributes:
        n: particles poured.
        atoms: atoms in the box at the end.
        steps: timesteps until the kinetic energy per particle fell below
            the threshold (or the step limit).
        kinetic: kinetic energy per particle at the end (lj units).
        settled: True if the threshold was reached.
        seconds: wall-clock time of the LAMMPS run.
        cpu_seconds: CPU time of this process during the run.
        positions: ``(atoms, 3)`` centres at the end; ``radii`` ``(atoms,)``.
    """

    n: int
    atoms: int
    steps: int
    kinetic: float
    settled: bool
    seconds: float
    cpu_seconds: float
    positions: np.ndarray
    radii: np.ndarray


def pour(n, width, depth=None, diameter=1.0, friction=0.5, timestep=TIMESTEP,
         threshold=1.0e-5, check_every=1000, max_steps=2_000_000, seed=12345,
         volume_fraction=0.3, log=None):
    """Pour ``n`` equal spheres into a walled box with LAMMPS's ``fix pour``
    and run until the kinetic energy per particle is below ``threshold``.

    The box is ``width`` x ``depth`` with walls on all four sides and a
    floor, the contact model that of :func:`setup_commands`. ``fix pour``
    inserts the spheres at random, without overlaps, at ``volume_fraction``
    in a region one diameter inside the walls, starting above the height
    the settled bed will have; the run goes on in blocks of ``check_every``
    steps until all are inserted and the kinetic energy per particle
    (translational plus rotational) is below ``threshold``, or
    ``max_steps``.

    Returns:
        :class:`Pour`.
    """
    lammps = import_lammps()
    n = count(n, "n", minimum=1)
    width = positive_finite(width, "width")
    depth = width if depth is None else positive_finite(depth, "depth")
    diameter = positive_finite(diameter, "diameter")
    volume = np.pi * diameter ** 3 / 6.0
    bed = n * volume / (0.58 * width * depth)  # the height of the settled bed, roughly
    inner = width - 2.0 * diameter, depth - 2.0 * diameter
    region_height = n * volume / (volume_fraction * inner[0] * inner[1]) * 1.1
    bottom = bed + 2.0 * diameter
    top = bottom + region_height
    model = contact_model(friction)
    commands = [
        "units lj", "atom_style sphere", "boundary f f fm", "comm_modify vel yes",
        f"region box block 0 {width:.17g} 0 {depth:.17g} 0 {top + diameter:.17g}",
        "create_box 1 box",
        f"neighbor {SKIN_DIAMETERS * diameter:.17g} bin",
        "neigh_modify delay 0 every 1 check yes",
        "pair_style granular", f"pair_coeff * * {model}",
        f"timestep {positive_finite(timestep, 'timestep'):.17g}",
        "fix gravity all gravity 1.0 vector 0 0 -1",
        "fix integrate all nve/sphere",
        f"fix floor all wall/gran granular {model} zplane 0 NULL",
        f"fix wallx all wall/gran granular {model} xplane 0 {width:.17g}",
        f"fix wally all wall/gran granular {model} yplane 0 {depth:.17g}",
        f"region source block {diameter:.17g} {width - diameter:.17g} {diameter:.17g} "
        f"{depth - diameter:.17g} {bottom:.17g} {top:.17g}",
        f"fix source all pour {n} 1 {int(seed)} region source diam one {diameter:.17g} "
        f"dens 1 1 vol {volume_fraction:.17g} 200",
        *KINETIC_COMPUTES, f"thermo {int(check_every)}"]
    start, cpu = time.perf_counter(), time.process_time()
    instance = lammps.lammps(cmdargs=["-log", log or "none", "-screen", "none", "-nocite"])
    try:
        instance.commands_list(commands)
        steps = 0
        kinetic = float("inf")
        settled = False
        while steps < max_steps:
            instance.command(f"run {int(check_every)}")
            steps += int(check_every)
            atoms = int(instance.get_natoms())
            kinetic = _kinetic(instance, atoms)
            if atoms == n and kinetic < threshold:
                settled = True
                break
        seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
        _, x, radius = _atoms(instance, 3)
        atoms = int(instance.get_natoms())
    finally:
        instance.close()
    return Pour(n, atoms, steps, kinetic, settled, seconds, cpu, x, radius)


#: a centre that moves more than this many of its radii counts as a mover
MOVER_RADII = 0.5


def _coordination(packing, positions, tol=1e-7):
    """Contacts per particle (particles, floor and walls) of ``packing``'s
    particles at ``positions``: gaps of at most ``tol`` of the radius sum,
    overlaps included (DEM contacts overlap), ``(N,)`` int64."""
    from ..neighbors import contact_pairs

    container = packing.container.for_dim(packing.dim)
    radii = packing.radii
    i, j, _, _, _ = contact_pairs(positions, radii, container, tol)
    counts = np.bincount(i, minlength=packing.n) + np.bincount(j, minlength=packing.n)
    for plane in container.boundaries(packing.dim):
        counts += plane.distance(positions) <= radii * (1.0 + tol)
    return counts


def compare(packing, steps=20000, friction=0.5, timestep=TIMESTEP, margin_diameters=2.0,
            rolling=None):
    """How far a BTR packing is from mechanics: settle it in LAMMPS
    (:func:`settle`) and compare before and after.

    The bulk window is :func:`btr.analysis.bulk_window` of the BTR packing
    with ``margin_diameters`` (the same window after the run); contacts
    count particles, the floor and walls with gaps of at most 1e-7 of the
    radius sum, overlaps included. A mover is a particle whose centre moved
    more than :data:`MOVER_RADII` of its radius. "Surface" is btr's surface
    flag (:attr:`btr.packing.Packing.surface`: still touchable by a further
    particle). ``rolling`` as in :func:`contact_model`.

    Returns:
        dict of plain numbers: ``n``, ``atoms`` (after the run), ``steps``,
        ``friction``, ``kinetic`` (per particle at the end), ``seconds``,
        ``cpu_seconds``; displacements in radii of each particle:
        ``mean_disp``, ``max_disp``, ``median_disp``; ``movers`` (fraction);
        ``surface`` (fraction of particles flagged), ``movers_surface``
        (fraction of the movers that are surface particles),
        ``mover_rate_surface`` and ``mover_rate_bulk`` (fraction of the
        surface / other particles that move), ``mean_disp_surface`` and
        ``mean_disp_bulk``; ``fraction_btr``, ``fraction_dem`` (bulk
        packing fraction), ``contacts_btr``, ``contacts_dem`` (mean contacts
        per particle in the bulk window), ``contacts_all_btr``,
        ``contacts_all_dem`` (over all particles), ``drop`` (mean vertical
        displacement of the particles, in radii, positive downwards).
    """
    from ..analysis import PackingFraction, bulk_window
    from ..containers import fold
    from ..packing import Packing

    result = settle(packing, steps=steps, friction=friction, timestep=timestep, rolling=rolling)
    radii = packing.radii
    moved = result.displacement / radii
    surface = np.asarray(packing.surface, dtype=bool)
    movers = moved > MOVER_RADII
    final = np.array(result.final)
    container = packing.container.for_dim(packing.dim)
    for axis, period in enumerate(container.periods(packing.dim)):
        if period > 0:
            final[:, axis] = fold(final[:, axis], period)
    after = Packing(final, radii, packing.supports, packing.meta)
    window = bulk_window(packing, margin_diameters)
    out = {"n": packing.n, "atoms": result.atoms, "steps": result.steps,
           "friction": float(friction), "rolling": rolling, "kinetic": result.kinetic,
           "seconds": result.seconds,
           "cpu_seconds": result.cpu_seconds, "mean_disp": float(moved.mean()),
           "median_disp": float(np.median(moved)), "max_disp": float(moved.max()),
           "movers": float(movers.mean()), "surface": float(surface.mean()),
           "movers_surface": float(surface[movers].mean()) if movers.any() else float("nan"),
           "mover_rate_surface": float(movers[surface].mean()) if surface.any() else float("nan"),
           "mover_rate_bulk": float(movers[~surface].mean()) if (~surface).any() else float("nan"),
           "mean_disp_surface": float(moved[surface].mean()) if surface.any() else float("nan"),
           "mean_disp_bulk": float(moved[~surface].mean()) if (~surface).any() else float("nan"),
           "drop": float(((result.initial[:, -1] - result.final[:, -1]) / radii).mean()),
           "window": None if window is None else [float(v) for v in window]}
    before_contacts = _coordination(packing, packing.positions)
    after_contacts = _coordination(packing, final)
    out["contacts_all_btr"] = float(before_contacts.mean())
    out["contacts_all_dem"] = float(after_contacts.mean())
    if window is None:
        out.update(fraction_btr=float("nan"), fraction_dem=float("nan"),
                   contacts_btr=float("nan"), contacts_dem=float("nan"))
        return out
    out["fraction_btr"] = PackingFraction(window=window).compute(packing).fraction
    out["fraction_dem"] = PackingFraction(window=window).compute(after).fraction
    inside = np.ones(packing.n, dtype=bool)
    for axis in range(packing.dim):
        inside &= (packing.positions[:, axis] >= window[2 * axis]) \
            & (packing.positions[:, axis] <= window[2 * axis + 1])
    out["contacts_btr"] = float(before_contacts[inside].mean())
    out["contacts_dem"] = float(after_contacts[inside].mean())
    return out
