"""Hook specifications of the simulator plugin layer (pluggy project name ``stiffcal``).

A plugin is a module (or object) with a ``@hookimpl`` function named like the spec below. The
built-in engines register through this very hook (:mod:`simulators.builtin`); third-party
distributions advertise their plugin module in the entry-point group ``stiffcal.simulators``::

    [project.entry-points."stiffcal.simulators"]
    myengine = "my_package.stiffcal_plugin"
"""

from __future__ import annotations

import pluggy

PROJECT = "stiffcal"
ENTRY_POINT_GROUP = "stiffcal.simulators"

hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def stiffcal_register_simulators(register):
    """Register simulators.

    Call ``register(cls)`` once for each simulator this plugin provides, where ``cls`` is a
    subclass of :class:`simulators.interface.Simulator` whose class attributes declare its
    ``name``, ``version``, ``dims`` and ``tests``. ``cls()`` must construct a ready simulator.
    A name registered twice is an error.
    """
