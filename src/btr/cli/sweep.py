"""``btr sweep``: an ensemble of runs of one command (a grid of parameters
and seeds) on Dask distributed, with one results table.

Dask is imported only inside the command, so that ``btr --help`` stays
quick."""
import logging
import os
import sys

from ..errors import ConfigurationError
from ._common import check_writable, count_arg


def _client(args, cases):
    """A Dask client: to ``--scheduler``, else to a new local cluster of
    ``--workers`` processes (one thread each). Returns (client, cluster)."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ConfigurationError("btr sweep needs Dask distributed: "
                                 "pip install 'btr[sweep]'") from None
    if args.scheduler:
        if args.workers is not None:
            raise ConfigurationError("--workers is for the local cluster, not with --scheduler")
        return Client(args.scheduler, timeout=30), None
    workers = args.workers if args.workers is not None else max(
        1, min(os.cpu_count() or 1, cases))
    if workers < 1:
        raise ConfigurationError("--workers must be at least 1")
    import dask

    # Two defaults of Dask cost a case a third of its time here (a 2D box of
    # 10^5 disks: 3.2 s of CPU in a worker, 1.9 s with both off, 2.0 s in
    # this process): the nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536,
    # which hands freed memory back at once (the engine allocates its arrays
    # again and again), and each worker samples its threads' stacks every
    # 10 ms for its profile. The workers get the allocator's default (unless
    # the environment sets the variable) and no profiler.
    with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                          "distributed.worker.profile.enabled": False}):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=logging.ERROR)
    return Client(cluster), cluster


def cmd_sweep(args):
    """``btr sweep``: run the spec's cases, write the packings and the table."""
    from ..sweep import TABLE_CSV, TABLE_PARQUET, Sweep, plot_sweep

    sweep = Sweep(args.spec)   # a bad spec fails here, before anything runs
    if os.path.exists(args.output) and not os.path.isdir(args.output):
        raise ConfigurationError(f"{args.output} exists and is not a folder")
    if args.plot:
        check_writable(args.plot, picture=True)
    total = len(sweep.cases)

    def progress(row):
        if args.quiet:
            return
        state = row["status"] if row["status"] == "done" else f"failed: {row['error']}"
        print(f"{row['file']}: {state} ({row['wall_s']:.2f} s)", file=sys.stderr)

    if args.serial and (args.scheduler or args.workers is not None):
        raise ConfigurationError("--serial runs without Dask: no --scheduler or --workers")
    client = cluster = None
    try:
        pending = len(sweep.pending(args.output))
        if pending and not args.serial:  # no cluster to start when all is done
            client, cluster = _client(args, pending)
        executor = client.get_executor() if client is not None else None
        rows = sweep.run(args.output, executor=executor, on_result=progress)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    if args.plot:
        plot_sweep(rows, args.plot, x=args.x)
    failed = sum(row["status"] != "done" for row in rows)
    if not args.quiet:
        print(f"{total} cases: {total - failed} done ({sweep.last_run_skipped} already), "
              f"{failed} failed; wrote {os.path.join(args.output, TABLE_PARQUET)} and "
              f"{TABLE_CSV}{' and ' + args.plot if args.plot else ''}")
    return 1 if failed else 0


def add_parsers(sub):
    """The ``sweep`` command."""
    sweep = sub.add_parser(
        "sweep", help="an ensemble: a grid of parameters and seeds of one command on Dask",
        description="Run every case of a TOML spec (command = heap|box|powder|drum, "
                    "[fixed] options, [grid] lists of options and seeds) as an independent "
                    "task on Dask distributed; write the packings and OUTDIR/results.parquet "
                    "and results.csv (a row per case). A rerun skips the cases done.")
    sweep.add_argument("spec", help="the sweep's TOML file")
    sweep.add_argument("-o", "--output", required=True, metavar="OUTDIR",
                       help="folder of the packings and the results table")
    sweep.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="connect to this Dask scheduler (e.g. tcp://host:8786; the "
                            "workers must see OUTDIR) instead of starting a local cluster")
    sweep.add_argument("--workers", type=count_arg, default=None, metavar="K",
                       help="worker processes of the local cluster (default: the cores, "
                            "at most the number of cases)")
    sweep.add_argument("--serial", action="store_true",
                       help="run the cases one after the other in this process, without Dask")
    sweep.add_argument("--plot", default=None, metavar="PNG",
                       help="draw the ensemble statistics (bulk packing fraction and contacts "
                            "against a grid parameter, error bars over seeds) into PNG")
    sweep.add_argument("--x", default=None, metavar="PARAM",
                       help="the parameter on the plot's horizontal axis (default: the first "
                            "grid parameter other than seed; -n is 'count')")
    sweep.add_argument("-q", "--quiet", action="store_true", help="no progress or summary")
    sweep.set_defaults(func=cmd_sweep)
