"""``btr paper``: the paper's figures and the validation table."""
import json
import os

from .._atomic import atomic_open


def cmd_paper(args):
    """``btr paper``: the paper's figures and the validation table."""
    from ..paper import FIGURES as ENGINE_FIGURES
    from ..paper.powder import FIGURES as POWDER_FIGURES
    from ..paper.powder import FULL as POWDER_FULL
    from ..paper.table import markdown, validation_rows

    figures = {**ENGINE_FIGURES, **POWDER_FIGURES}

    os.makedirs(args.outdir, exist_ok=True)
    names = list(figures) + ["table"] if args.figure == "all" else [args.figure]
    for name in names:
        if name == "table":
            table = markdown(validation_rows())
            target = os.path.join(args.outdir, "validation_table.md")
            with atomic_open(target, "w") as stream:
                stream.write(table + "\n")
            print(table)
            print(f"wrote {target}")
            continue
        function, filename = figures[name]
        target = os.path.join(args.outdir, filename)
        options = {}
        if args.full and name == "fig8":
            options["n"] = 1_000_000
        if args.full and name == "fig13":
            options.update(n=1_000_000, revolutions=1)
        if args.full and name == "fig15":
            options.update(max_n=1_000_000, box_n=1_000_000)
        if args.full and name in POWDER_FIGURES:
            options.update(POWDER_FULL)
        measured = function(target, **options)
        print(f"wrote {target}: {json.dumps(measured)}")
    return 0


def add_parsers(sub):
    """The ``paper`` command."""
    paper = sub.add_parser("paper", help="regenerate the paper's figures and the validation table")
    paper.add_argument("figure", choices=("fig1", "fig6", "fig8", "fig10", "fig11", "fig13",
                                        "fig15", "table", "all"))
    paper.add_argument("--outdir", default="paper-figures", help="where to write (default "
                                                                  "paper-figures/)")
    paper.add_argument("--full", action="store_true",
                       help="paper sizes: Fig. 8 with 10^6 particles, Fig. 13 with 10^6 "
                            "disks (one revolution), Fig. 15 up to 10^6 (minutes instead of "
                            "seconds); Figs. 10-11: the powder of 6*10^6 particles, L = 8000 "
                            "(hours)")
    paper.set_defaults(func=cmd_paper)
