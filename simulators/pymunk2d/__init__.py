"""pymunk2d: an independent 2D DEM engine on pymunk, for cross-validating the numba engine.

* :mod:`.law`: linear contact law, frictionless walls, local damping (pure numpy).
* :mod:`.servo`: servo walls and wall stresses.
* :mod:`.bodies`: pymunk bodies, integration and broad phase (the only module importing pymunk).
* :mod:`.world`: the state of a run and its leapfrog step.
* :mod:`.generate`: random non-overlapping assemblies.
* :mod:`.procedure`: compaction and the two biaxial tests.
* :mod:`.simulator`: :class:`PymunkDEM`, the plugin-facing engine (name ``"pymunk"``).
"""
