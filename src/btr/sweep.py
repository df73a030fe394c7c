"""Ensembles: run a grid of parameters and seeds of one ``btr`` command as
independent tasks on any :class:`concurrent.futures.Executor` (a Dask
client's ``get_executor()``, a process pool) and collect one results table.

A sweep is described by a spec (a TOML file or the same as a dict)::

    command = "box"          # heap, box, powder or drum
    [fixed]                  # options given to every case
    dim = 2
    width = 200
    radius = 1.0
    [grid]                   # every combination is a case (here 2 x 3)
    n = [1000, 2000]
    seed = [1, 2, 3]

The keys are the command's own option names (``n`` is ``-n``, ``width`` is
``--width``, ``source-x`` is ``--source-x``); ``true`` gives a flag such as
``periodic``, ``false`` leaves it out; a list in ``[fixed]`` (or a list
inside a grid list) is joined by commas, as ``--radii 0.5,1.0``. A case is
the command's argument list, parsed by the command's own parser
(:func:`btr.cli.build_parser`) when the sweep is built, so that a bad spec
fails before anything runs, and run in the worker by the command's own
function, so a case does exactly what ``btr box ...`` does. The sweep adds
``-o OUTDIR/NAME.npz`` (a name made from the grid values, stable across
runs), ``--no-png`` and ``-q``.

The results table (:data:`MEASURES`) has a row per finished case and is
written atomically after each one, as ``results.parquet`` and
``results.csv``; a second run of the same sweep skips the cases that the
table says are done with the same arguments and whose file exists.

Example (in this process, no executor):
    >>> import tempfile, btr.sweep
    >>> spec = {"command": "box", "fixed": {"width": 12, "radius": 1.0, "n": 20},
    ...         "grid": {"seed": [1, 2]}}
    >>> sweep = btr.sweep.Sweep(spec)
    >>> [case.name for case in sweep.cases]
    ['box_seed-1', 'box_seed-2']
    >>> with tempfile.TemporaryDirectory() as outdir:
    ...     rows = sweep.run(outdir)
    ...     again = sweep.run(outdir)          # nothing left to do
    >>> [(row["seed"], row["status"], row["n"]) for row in rows]
    [(1, 'done', 20), (2, 'done', 20)]
    >>> sweep.last_run_skipped
    2
"""
import argparse
import concurrent.futures
import contextlib
import csv
import hashlib
import io
import itertools
import math
import os
import re
import shlex
import time

from ._atomic import atomic_path
from .errors import BTRError, ConfigurationError

__all__ = ["COMMANDS", "MEASURES", "STATUS_COLUMNS", "Case", "Sweep", "ensemble_statistics",
           "plot_sweep", "read_results", "run_case", "run_sweep"]

#: the commands a sweep can run
COMMANDS = ("heap", "box", "powder", "drum")

#: the measured columns of the results table, after the parameters and the
#: status columns: number of particles, bulk packing (area or volume)
#: fraction and bulk contacts (:func:`btr.analysis.bulk_summary`), mean
#: surface height (:class:`btr.analysis.SurfaceHeight`), and the angle of
#: repose in degrees (:class:`btr.analysis.HeapShape` on an open floor, the
#: free-surface angle of :class:`btr.analysis.drum.DrumSurface` in a drum;
#: empty otherwise)
MEASURES = ("n", "packing_fraction_bulk", "mean_contacts_bulk", "mean_height",
            "angle_of_repose_deg")

#: the columns that say how a case went: ``status`` (done or failed), its
#: one-line ``error``, the packing ``file`` (relative to the output folder),
#: ``wall_s`` (seconds the command took in the worker) and ``args`` (the
#: case's argument list, which a rerun compares before it skips the case)
STATUS_COLUMNS = ("status", "error", "file", "wall_s", "args")

#: the file names of the results table in the output folder
TABLE_PARQUET = "results.parquet"
TABLE_CSV = "results.csv"

# options the sweep sets itself (by their destination)
_RESERVED = {"output": "-o", "png": "--png", "no_png": "--no-png", "quiet": "-q",
             "json": "--json", "progress": "--progress", "help": "--help"}
_SPEC_KEYS = ("command", "fixed", "grid")


class Case:
    """One case of a sweep: a command's argument list and what it is named.

    Attributes:
        index: position in the sweep (grid order, last key fastest).
        name: the file stem, from the grid values (stable across runs).
        params: ``{column: value}`` of the spec's options (fixed and grid),
            keyed by the option's destination (``-n`` is ``count``) and
            with the parsed value (the command's default seed included).
        argv: the arguments after ``btr`` (without the output options).
        quiet: the options that keep the command from drawing and printing
            (``--no-png``, ``-q``: those the command has).
    """

    def __init__(self, index, name, params, argv, quiet=()):
        self.index = index
        self.name = name
        self.params = params
        self.argv = argv
        self.quiet = list(quiet)

    def full_argv(self, outdir):
        """The argument list with ``-o`` into ``outdir`` and :attr:`quiet`."""
        return self.argv + ["-o", os.path.join(os.path.abspath(outdir), self.name + ".npz")] \
            + self.quiet

    def __repr__(self):
        return f"Case({self.index}, {self.name!r}, {shlex.join(self.argv)!r})"


def _subcommand_parser(command):
    """The parser of ``btr COMMAND`` (from :func:`btr.cli.build_parser`)."""
    from .cli import build_parser

    parser = build_parser()
    for action in parser._actions:  # argparse keeps the subparsers as an action
        if isinstance(action, argparse._SubParsersAction):
            return parser, action.choices[command]
    raise ConfigurationError("the btr parser has no commands")  # pragma: no cover


def _format_value(value, key):
    """The command-line text of one TOML value (lists joined by commas)."""
    if isinstance(value, bool):
        raise ConfigurationError(f"{key}: true/false inside a list")
    if isinstance(value, (list, tuple)):
        if not value:
            raise ConfigurationError(f"{key}: empty list")
        return ",".join(_format_value(item, key) for item in value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (int, str)):
        return str(value)
    raise ConfigurationError(f"{key}: cannot give {type(value).__name__} {value!r} as an option")


def _name_part(value):
    text = value if isinstance(value, str) else (
        ",".join(_name_part(v) for v in value) if isinstance(value, (list, tuple))
        else str(value).lower())
    return re.sub(r"[^A-Za-z0-9.+,=-]", "_", text)


def _parse_quietly(parser, argv):
    """Parse ``argv``; a rejection becomes a :class:`ConfigurationError`
    with the parser's one-line message."""
    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured), contextlib.redirect_stdout(captured):
            return parser.parse_args(argv)
    except SystemExit:
        message = captured.getvalue().strip().splitlines()
        # the parser's line without its "btr box: error: " (the caller names the case)
        raise ConfigurationError(re.sub(r"^btr \S+: error: ", "", message[-1])
                                 if message else "rejected") from None


def load_spec(source):
    """A spec as a dict: ``source`` is a dict, or the path of a TOML file."""
    import tomllib

    if isinstance(source, dict):
        return source
    try:
        with open(source, "rb") as stream:
            return tomllib.load(stream)
    except tomllib.TOMLDecodeError as error:
        raise ConfigurationError(f"{source}: not TOML: {error}") from None


class Sweep:
    """A grid of cases of one command (see the module's docstring).

    Args:
        spec: a dict with ``command``, ``fixed`` (optional) and ``grid``, or
            the path of a TOML file with them.

    Raises:
        ConfigurationError: not TOML, an unknown command, key or option, an
            option the sweep sets itself (``output``, ``png``, ``quiet``,
            ...), an empty grid or grid list, or a case that the command's
            parser rejects (a grid value of the wrong kind), with the case.
    """

    def __init__(self, spec):
        spec = load_spec(spec)
        unknown = sorted(set(spec) - set(_SPEC_KEYS))
        if unknown:
            raise ConfigurationError(f"unknown key {unknown[0]!r} in the spec "
                                     f"(it has {', '.join(_SPEC_KEYS)})")
        command = spec.get("command")
        if command not in COMMANDS:
            raise ConfigurationError(f"command must be one of {', '.join(COMMANDS)}, "
                                     f"got {command!r}")
        fixed = spec.get("fixed", {})
        grid = spec.get("grid")
        if not isinstance(fixed, dict) or not isinstance(grid, dict):
            raise ConfigurationError("[fixed] and [grid] must be tables")
        if not grid:
            raise ConfigurationError("the grid is empty: give at least one list in [grid]")
        for key, values in grid.items():
            if not isinstance(values, list) or not values:
                raise ConfigurationError(f"grid {key}: give a non-empty list of values")
        both = sorted(set(fixed) & set(grid))
        if both:
            raise ConfigurationError(f"{both[0]} is both fixed and in the grid")
        self.command = command
        self.fixed = dict(fixed)
        self.grid = {key: list(values) for key, values in grid.items()}
        self.last_run_skipped = 0
        self._parser, sub = _subcommand_parser(command)
        self._actions = {}
        named = {}
        for key in itertools.chain(self.fixed, self.grid):
            self._actions[key] = self._action(sub, key)
            other = named.setdefault(self._actions[key][1].dest, key)
            if other != key:
                raise ConfigurationError(f"{other} and {key} are the same option")
        extra = [option for option in ("--no-png", "-q") if option in sub._option_string_actions]
        self.cases = self._build_cases(extra)

    def _action(self, sub, key):
        option = ("-" if len(key) == 1 else "--") + key
        action = sub._option_string_actions.get(option)
        if action is None:  # exact names only, no abbreviations
            raise ConfigurationError(f"btr {self.command} has no option {option}")
        if action.dest in _RESERVED:
            raise ConfigurationError(f"{option} is set by the sweep, not by the spec")
        return option, action

    def _arguments(self, key, value):
        option, action = self._actions[key]
        if action.nargs == 0:  # a flag
            if not isinstance(value, bool):
                raise ConfigurationError(f"{key} is a flag: give true or false, "
                                         f"got {value!r}")
            return [option] if value else []
        if isinstance(value, bool):
            raise ConfigurationError(f"{option} takes a value, not {str(value).lower()}")
        return [option, _format_value(value, key)]

    def _build_cases(self, extra):
        keys = list(self.grid)
        cases = []
        names = {}
        for index, values in enumerate(itertools.product(*self.grid.values())):
            chosen = dict(zip(keys, values))
            argv = [self.command]
            for key, value in itertools.chain(self.fixed.items(), chosen.items()):
                argv += self._arguments(key, value)
            name = "_".join([self.command] + [f"{_name_part(key)}-{_name_part(value)}"
                                              for key, value in chosen.items()])
            try:
                args = _parse_quietly(self._parser, argv + ["-o", "case.npz"] + extra)
            except ConfigurationError as error:
                raise ConfigurationError(f"case {name}: {error}") from None
            params = {}
            for key in itertools.chain(self.fixed, self.grid):
                dest = self._actions[key][1].dest
                params[dest] = _column_value(getattr(args, dest))
            params.setdefault("seed", getattr(args, "seed", None))
            case = Case(index, name, params, argv, extra)
            names.setdefault(name, []).append(case)
            cases.append(case)
        for same in names.values():  # values that differ only in unsafe characters
            if len(same) > 1:
                for case in same:
                    digest = hashlib.sha256(shlex.join(case.argv).encode()).hexdigest()[:8]
                    case.name = f"{case.name}-{digest}"
        return cases

    def columns(self):
        """The columns of the results table, in order."""
        return list(self.cases[0].params) + list(STATUS_COLUMNS) + list(MEASURES)

    def run(self, outdir, executor=None, on_result=None):
        """Run every case not done yet; return the rows of the results table.

        Args:
            outdir: the folder of the packings and the table (created if
                missing; with a remote executor the workers must see it at
                the same path).
            executor: a :class:`concurrent.futures.Executor` whose
                ``submit(run_case, argv)`` runs a case (a Dask client's
                ``get_executor()``, a ``ProcessPoolExecutor``); None runs the
                cases one after the other in this process.
            on_result: called with each finished row (done or failed) as it
                arrives, e.g. to print progress.

        Returns:
            list of dicts, one per case, in grid order. A failed case has
            ``status`` ``"failed"`` and its one-line ``error``; the others
            go on. Interrupted (Ctrl-C), the table on disk holds the cases
            finished so far; cases not started are cancelled.
        """
        outdir = os.fspath(outdir)
        os.makedirs(outdir, exist_ok=True)
        rows, todo = self._done(outdir)
        for case in todo:
            path = os.path.join(outdir, case.name + ".npz")
            if os.path.exists(path):  # made with other arguments, or by a failed run
                os.unlink(path)
        self.last_run_skipped = len(rows)
        if todo:
            self._run_cases(todo, outdir, executor, rows, on_result)
        self._write(outdir, rows)
        return [rows[index] for index in sorted(rows)]

    def _done(self, outdir):
        """({index: row} of the cases done, [cases to run]) from the table in
        ``outdir``: a case is done when its row says so, with the same
        arguments, and its file exists."""
        previous = {row["file"]: row for row in read_results(outdir, missing_ok=True)}
        rows = {}
        todo = []
        for case in self.cases:
            old = previous.get(case.name + ".npz")
            if old is not None and old.get("status") == "done" \
                    and old.get("args") == shlex.join(case.argv) \
                    and os.path.exists(os.path.join(outdir, case.name + ".npz")):
                rows[case.index] = self._row(case, old)
            else:
                todo.append(case)
        return rows, todo

    def pending(self, outdir):
        """The cases that :meth:`run` would run in ``outdir`` (those not done)."""
        if not os.path.isdir(outdir):
            return list(self.cases)
        return self._done(os.fspath(outdir))[1]

    def _run_cases(self, todo, outdir, executor, rows, on_result):
        def finish(case, outcome):
            rows[case.index] = self._row(case, outcome)
            self._write(outdir, rows)
            if on_result is not None:
                on_result(rows[case.index])

        if executor is None:
            for case in todo:
                finish(case, run_case(case.full_argv(outdir)))
            return
        futures = {executor.submit(run_case, case.full_argv(outdir)): case for case in todo}
        try:
            for future in concurrent.futures.as_completed(futures):
                try:
                    outcome = future.result()
                except Exception as error:  # the worker died, the task was lost
                    outcome = {"status": "failed", "error": _one_line(error)}
                finish(futures[future], outcome)
        finally:
            for future in futures:
                future.cancel()

    def _row(self, case, outcome):
        row = dict(case.params)
        row.update({"status": outcome.get("status"), "error": outcome.get("error"),
                    "file": case.name + ".npz", "wall_s": outcome.get("wall_s"),
                    "args": shlex.join(case.argv)})
        for key in MEASURES:
            row[key] = outcome.get(key)
        return row

    def _write(self, outdir, rows):
        ordered = [rows[index] for index in sorted(rows)]
        write_results(outdir, ordered, self.columns())


def run_sweep(spec, outdir, executor=None, on_result=None):
    """Build a :class:`Sweep` from ``spec`` and run it (see :meth:`Sweep.run`)."""
    return Sweep(spec).run(outdir, executor=executor, on_result=on_result)


def _one_line(error):
    text = str(error) if isinstance(error, BTRError) else f"{type(error).__name__}: {error}"
    return " ".join(text.split())


def _finite(value):
    return float(value) if value is not None and math.isfinite(value) else None


def case_measures(packing):
    """The measured columns (:data:`MEASURES`) of one packing, as a dict."""
    from .analysis import HeapShape, SurfaceHeight, bulk_summary

    out = dict.fromkeys(MEASURES)
    out["n"] = packing.n
    if packing.n == 0:
        return out
    bulk = bulk_summary(packing)
    out["packing_fraction_bulk"] = bulk["packing_fraction_bulk"]
    out["mean_contacts_bulk"] = bulk["mean_contacts_bulk"]
    out["mean_height"] = _finite(SurfaceHeight().compute(packing).mean_height)
    container = packing.container
    if not container.bounded:  # a heap
        out["angle_of_repose_deg"] = _finite(HeapShape().compute(packing).angle_deg)
    elif container.rotation_axis() is not None:  # a drum: its free surface
        from .analysis.drum import DrumSurface

        try:
            out["angle_of_repose_deg"] = _finite(DrumSurface().compute(packing).angle)
        except ConfigurationError:  # too few particles for a surface
            pass
    return out


def run_case(argv):
    """Run one case in this process: ``btr ARGV`` through the command's own
    parser and function, then measure the packing it wrote.

    This is what a sweep submits to its executor (a plain function of a list
    of strings, so any executor can ship it).

    Args:
        argv: the arguments after ``btr``, with ``-o FILE``.

    Returns:
        dict with ``status`` (``"done"`` or ``"failed"``), ``error`` (one
        line, or None), ``wall_s`` (seconds the command took) and the
        :data:`MEASURES` (None for a failed case).
    """
    from .cli import build_parser
    from .packing import load

    start = time.perf_counter()
    try:
        args = _parse_quietly(build_parser(), list(argv))
        with contextlib.redirect_stdout(io.StringIO()):
            status = args.func(args)
        if status:
            raise ConfigurationError(f"btr {argv[0]} exited with status {status}")
        wall = time.perf_counter() - start
        out = case_measures(load(args.output))
    except Exception as error:
        return {"status": "failed", "error": _one_line(error),
                "wall_s": time.perf_counter() - start}
    out.update(status="done", error=None, wall_s=wall)
    return out


def _column_value(value):
    """A parsed option value as a table cell (lists as comma-joined text)."""
    if isinstance(value, (list, tuple)):
        return ",".join(repr(v) if isinstance(v, float) else str(v) for v in value)
    return value


#: the types of the status and measure columns (the parameters' follow their values)
_COLUMN_TYPES = {"status": "string", "error": "string", "file": "string", "wall_s": "float64",
                 "args": "string", "n": "int64", **{m: "float64" for m in MEASURES[1:]}}


def _arrow_column(values, kind=None):
    """A pyarrow array of one column: of type ``kind`` (a pyarrow type name)
    if given, else bool, int64, float64 or string, the first that holds
    every value."""
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if kind is not None:
        kind = getattr(pa, kind)()
        if kind == pa.float64():
            values = [None if v is None else float(v) for v in values]
    elif present and all(isinstance(v, bool) for v in present):
        kind = pa.bool_()
    elif present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        kind = pa.int64()
    elif present and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                         for v in present):
        kind = pa.float64()
        values = [None if v is None else float(v) for v in values]
    else:
        kind = pa.string()
        values = [None if v is None else str(v) for v in values]
    return pa.array(values, type=kind)


def write_results(outdir, rows, columns):
    """Write ``rows`` (dicts) as ``results.parquet`` and ``results.csv`` in
    ``outdir``, each atomically (a reader never sees half a table)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({column: _arrow_column([row.get(column) for row in rows],
                                            _COLUMN_TYPES.get(column))
                      for column in columns})
    with atomic_path(os.path.join(outdir, TABLE_PARQUET)) as tmp:
        pq.write_table(table, tmp)
    with atomic_path(os.path.join(outdir, TABLE_CSV)) as tmp:
        with open(tmp, "w", newline="") as stream:
            writer = csv.writer(stream)
            writer.writerow(columns)
            for row in rows:
                writer.writerow(["" if row.get(c) is None else row.get(c) for c in columns])


def read_results(outdir, missing_ok=False):
    """The rows of ``OUTDIR/results.parquet`` as a list of dicts (``[]``
    when there is none and ``missing_ok``)."""
    import pyarrow.parquet as pq

    path = os.path.join(os.fspath(outdir), TABLE_PARQUET)
    if not os.path.exists(path):
        if missing_ok:
            return []
        raise ConfigurationError(f"{path}: no results table")
    try:
        return pq.read_table(path).to_pylist()
    except Exception as error:
        raise ConfigurationError(f"{path}: not a results table: {_one_line(error)}") from None


def _parameters(rows):
    """The parameter columns of a table's rows (those before ``status``)."""
    keys = list(rows[0]) if rows else []
    return keys[:keys.index("status")] if "status" in keys else []


def ensemble_statistics(rows, x, measure):
    """Mean and spread over seeds of ``measure`` against parameter ``x``.

    The done rows are grouped by every parameter except ``seed``; each group
    gives one point.

    Args:
        rows: rows of a results table (:func:`read_results`, :meth:`Sweep.run`).
        x: the parameter column on the horizontal axis.
        measure: a column of :data:`MEASURES`.

    Returns:
        list of dicts, one per group, sorted by the other parameters and
        ``x``: ``group`` (dict of the other parameters that vary), ``x``,
        ``mean``, ``std`` (sample standard deviation over seeds, 0 for one
        seed), ``sem`` (std / sqrt(count)) and ``count`` (cases with a value).

    Example:
        >>> rows = [{"count": n, "seed": s, "status": "done", "m": v}
        ...         for n, s, v in [(1, 1, 0.5), (1, 2, 0.7), (2, 1, 0.8)]]
        >>> [(p["x"], round(p["mean"], 3), p["count"])
        ...  for p in ensemble_statistics(rows, "count", "m")]
        [(1, 0.6, 2), (2, 0.8, 1)]
    """
    parameters = _parameters(rows) if rows and "status" in rows[0] else \
        [k for k in (rows[0] if rows else {}) if k not in MEASURES]
    if rows and x not in rows[0]:
        raise ConfigurationError(f"no parameter {x!r} in the table "
                                 f"(it has {', '.join(parameters)})")
    others = [p for p in parameters if p not in ("seed", x)]
    varying = [p for p in others if len({row[p] for row in rows}) > 1]
    groups = {}
    for row in rows:
        value = row.get(measure)
        if row.get("status") != "done" or value is None or not math.isfinite(value):
            continue
        key = tuple((p, row[p]) for p in varying) + ((x, row[x]),)
        groups.setdefault(key, []).append(float(value))
    points = []
    for key in sorted(groups, key=lambda k: tuple(str(v) if not isinstance(v, (int, float))
                                                  else v for _, v in k)):
        values = groups[key]
        mean = sum(values) / len(values)
        std = math.sqrt(sum((v - mean) ** 2 for v in values) / (len(values) - 1)) \
            if len(values) > 1 else 0.0
        points.append({"group": dict(key[:-1]), "x": key[-1][1], "mean": mean, "std": std,
                       "sem": std / math.sqrt(len(values)), "count": len(values)})
    return points


def plot_sweep(rows, path, x=None, measures=MEASURES[1:]):
    """Draw the ensemble statistics of a results table into ``path``: each
    measure against parameter ``x``, one line per combination of the other
    varying parameters, error bars the standard error over seeds.

    Args:
        rows: rows of a results table.
        path: picture to write (any Matplotlib format).
        x: the parameter on the horizontal axis (default: the first
            parameter other than ``seed`` that takes several values).
        measures: the columns to draw, one panel each (default: every
            measure but ``n``; those with no value in any done row, such as
            the angle of repose in a box, are left out).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from .pictures.files import save_figure

    if not any(row.get("status") == "done" for row in rows):
        raise ConfigurationError("no finished case in the table: there is nothing to draw")
    parameters = _parameters(rows)
    if x is None:
        varying = [p for p in parameters if p != "seed" and len({r[p] for r in rows}) > 1]
        x = varying[0] if varying else "seed"
    panels = [(m, ensemble_statistics(rows, x, m)) for m in measures]
    panels = [(m, points) for m, points in panels if points]
    if not panels:
        raise ConfigurationError(f"none of {', '.join(measures)} has a value to draw")
    figure = Figure(figsize=(4.5 * len(panels), 4.0))
    FigureCanvasAgg(figure)
    axes = figure.subplots(1, len(panels), squeeze=False)[0]
    for ax, (measure, points) in zip(axes, panels):
        lines = {}
        for point in points:
            label = ", ".join(f"{k}={v}" for k, v in point["group"].items())
            lines.setdefault(label, []).append(point)
        for label, line in lines.items():
            ax.errorbar([p["x"] for p in line], [p["mean"] for p in line],
                        yerr=[p["sem"] for p in line], marker="o", capsize=3,
                        label=label or None)
        counts = sorted({p["count"] for p in points})
        seeds = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"
        ax.set_xlabel(x)
        ax.set_ylabel(measure.replace("_", " "))
        ax.set_title(f"mean over {seeds} seeds, bars: standard error", fontsize=9)
        if any(lines):
            ax.legend(fontsize=8)
    figure.tight_layout()
    save_figure(figure, path)
