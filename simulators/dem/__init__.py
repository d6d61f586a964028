"""The in-house numba DEM engine: 2D discs and 3D spheres, linear contacts, servo walls.

:class:`simulators.dem.simulator.NumbaDEM` (registered as ``numba``) implements the simulator
interface; see ``docs/dem.md``. Modules: ``_kernels`` (time step), ``_neighbours`` (Verlet
lists), ``generate`` (random assemblies), ``state`` (the working arrays), ``procedures``
(compaction, stiffness ramp, small-strain tests), ``options`` (engine options), ``export`` (VTK).
"""
