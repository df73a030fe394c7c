"""``btr export``: files for OVITO, ParaView and DEM codes, and the contact
network."""
import os

from ._common import check_writable


def cmd_export(args):
    """``btr export``: write the packing in another format."""
    from ..io import FORMATS, export
    from ..packing import load

    packing = load(args.file)
    output = args.output
    if output is None:
        output = os.path.splitext(args.file)[0] + FORMATS[args.format][1]
    check_writable(output, avoid=(args.file,))
    export(packing, output, args.format)
    print(f"wrote {output} ({packing.n} particles, {args.format})")
    return 0


def add_parsers(sub):
    """The ``export`` command."""
    export = sub.add_parser("export", help="write XYZ, LAMMPS dump or VTK for OVITO, ParaView "
                                           "and DEM codes, or the contact network as CSV")
    export.add_argument("file")
    export.add_argument("--format", required=True, choices=("xyz", "lammps", "vtk", "contacts"))
    export.add_argument("-o", "--output", help="output file (default: FILE with .xyz, .dump, "
                                               ".vtu or .csv)")
    export.set_defaults(func=cmd_export)
