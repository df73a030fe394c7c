"""``btr export``: files for OVITO, ParaView and DEM codes, and the contact
network."""
import os

from ._common import check_writable, count_arg, positive_arg

#: the formats on the command line, in the order of the help
FORMAT_CHOICES = ("xyz", "lammps", "lammps-data", "text", "vtk", "contacts")


def cmd_export(args):
    """``btr export``: write the packing in another format."""
    from ..io import FORMATS, export
    from ..packing import load

    packing = load(args.file)
    output = args.output
    if output is None:
        output = os.path.splitext(args.file)[0] + FORMATS[args.format][1]
    check_writable(output, avoid=(args.file,))
    options = {name: value for name, value in (("types", args.types), ("density", args.density),
                                               ("type_bins", args.type_bins))
               if value is not None}
    export(packing, output, args.format, **options)
    print(f"wrote {output} ({packing.n} particles, {args.format})")
    return 0


def add_parsers(sub):
    """The ``export`` command."""
    export = sub.add_parser("export", help="write XYZ, a LAMMPS dump or data file, x y z r text "
                                           "or VTK for OVITO, ParaView and DEM codes, or the "
                                           "contact network as CSV")
    export.add_argument("file")
    export.add_argument("--format", required=True, choices=FORMAT_CHOICES,
                        help="lammps-data: a LAMMPS data file (atom_style sphere) to start a "
                             "DEM run from; text: x y z r lines (Yade ymport.text)")
    export.add_argument("-o", "--output", help="output file (default: FILE with .xyz, .dump, "
                                               ".data, .txt, .vtu or .csv)")
    export.add_argument("--types", choices=("one", "radius"),
                        help="lammps-data: atom types, one for all (default) or by radius class "
                             "(one per distinct radius up to --type-bins, else equal-width bins)")
    export.add_argument("--type-bins", type=count_arg,
                        help="lammps-data: the largest number of radius classes (default 8)")
    export.add_argument("--density", type=positive_arg,
                        help="lammps-data: particle density, mass per volume (default 1)")
    export.set_defaults(func=cmd_export)
