"""Reproductions of the paper's figures (``btr paper FIG``), each drawn from
real runs of the engine."""
from .figures import FIGURES, figure1, figure6, figure8, figure15

__all__ = ["FIGURES", "figure1", "figure6", "figure8", "figure15"]
