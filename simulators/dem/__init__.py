"""The in-house numba DEM engine: 2D discs and 3D spheres, linear contacts, servo walls.

:class:`simulators.dem.simulator.NumbaDEM` (registered as ``numba``) implements the simulator
interface; see ``docs/dem.md``. Modules: ``_kernels`` (time step), ``_neighbours`` (Verlet
lists), ``state`` (the working arrays), ``procedures`` (compaction, stiffness ramp, small-strain
tests), ``options`` (engine options), ``warmup`` / ``warmup_child`` (the cold-start compile). The
random assembly (:mod:`simulators.generate`) and the procedure's options
(:mod:`simulators.procedure_options`) are the interface's, shared with the LAMMPS engine.
"""
