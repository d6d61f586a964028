"""The parameter studies of Qu et al. (2019), Sections 3 and 4.2, as reusable machinery.

* :mod:`.table` -- a resumable CSV table: one row per point, appended as soon as it is known;
  points already in the table are not recomputed.
* :mod:`.runner` -- independent jobs in parallel worker processes (``ProcessPoolExecutor``),
  results handed back one by one as they finish.
* :mod:`.packings` -- compacted packings cached as ``.npz`` beside the table.
* :mod:`.stiffness` -- the vertical stiffness component ``C2222`` (2D) / ``C3333`` (3D) of one
  packing from DEM, the exact linear engine, the generalised kinematic (Eq. 13) and static
  solutions and the simplified kinematic (Eq. 21) and static closed forms (Figs. 6-8).
* :mod:`.psd` -- the particle-size distributions of Table 2 and their uniformity coefficients.
* :mod:`.study` -- a stiffness study: packings, then points, then a summary.
* :mod:`.report` -- the plain-text tables the commands print.
* :mod:`.plots` -- the figures (matplotlib Agg, PNG); nothing else imports matplotlib.

The commands are in :mod:`calib.cli.study_cmds`; the user documentation is ``docs/studies.md``.
"""
