"""File formats for other programs: extended XYZ, LAMMPS dump, VTK (``btr export``)."""
from .export import FORMATS, export

__all__ = ["FORMATS", "export"]
