"""File formats for other programs: extended XYZ, LAMMPS dump, VTK and the
contact network as CSV (``btr export``)."""
from .export import FORMATS, export

__all__ = ["FORMATS", "export"]
