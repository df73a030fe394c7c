"""The deposition engine: the :class:`~btr.engine.simulation.Simulation`
object and the state that drives the compiled kernels."""
