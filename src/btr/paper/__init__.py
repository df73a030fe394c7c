"""Reproductions of the paper's figures (``btr paper FIG``), each drawn from
real runs of the engine."""
from .drum import figure13
from .figures import FIGURES, figure1, figure6, figure8, figure15

FIGURES["fig13"] = (figure13, "fig13_drum.png")

__all__ = ["FIGURES", "figure1", "figure6", "figure8", "figure13", "figure15"]
