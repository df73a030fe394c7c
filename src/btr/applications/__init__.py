"""The paper's applications, each a module of its own on top of the engine
(:class:`~btr.engine.simulation.Simulation` and its operations):

* :mod:`btr.applications.powder` -- the cohesive nano-powder: rigid
  clusters cut into blocks and sedimented again, cycle after cycle (paper,
  Sec. 5);
* :mod:`btr.applications.drum` -- dynamic BTR in a slowly rotating drum
  (paper, Sec. 6).
"""
