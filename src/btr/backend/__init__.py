"""Numba kernels of btr: pure functions over NumPy arrays.

Everything that runs per particle or per event lives here, compiled with the
options in :mod:`btr.backend.jit`. The rest of the package only prepares arrays,
calls these kernels and interprets their status codes.
"""
