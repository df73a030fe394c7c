"""``btr paper``: the paper's figures and the validation table."""
import json
import os

from .._atomic import atomic_open


def cmd_paper(args):
    """``btr paper``: the paper's figures and the validation table."""
    from ..paper import FIGURES
    from ..paper.table import markdown, validation_rows

    os.makedirs(args.outdir, exist_ok=True)
    names = list(FIGURES) + ["table"] if args.figure == "all" else [args.figure]
    for name in names:
        if name == "table":
            table = markdown(validation_rows())
            target = os.path.join(args.outdir, "validation_table.md")
            with atomic_open(target, "w") as stream:
                stream.write(table + "\n")
            print(table)
            print(f"wrote {target}")
            continue
        function, filename = FIGURES[name]
        target = os.path.join(args.outdir, filename)
        options = {}
        if args.full and name == "fig8":
            options["n"] = 1_000_000
        if args.full and name == "fig13":
            options.update(n=1_000_000, revolutions=1)
        if args.full and name == "fig15":
            options.update(max_n=1_000_000, box_n=1_000_000)
        measured = function(target, **options)
        print(f"wrote {target}: {json.dumps(measured)}")
    return 0


def add_parsers(sub):
    """The ``paper`` command."""
    paper = sub.add_parser("paper", help="regenerate the paper's figures and the validation table")
    paper.add_argument("figure", choices=("fig1", "fig6", "fig8", "fig13", "fig15", "table", "all"))
    paper.add_argument("--outdir", default="paper-figures", help="where to write (default "
                                                                  "paper-figures/)")
    paper.add_argument("--full", action="store_true",
                       help="paper sizes: Fig. 8 with 10^6 particles, Fig. 13 with 10^6 "
                            "disks (one revolution), Fig. 15 up to 10^6 (minutes instead of "
                            "seconds)")
    paper.set_defaults(func=cmd_paper)
