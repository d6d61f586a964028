"""The exact small-strain (linear-response) engine.

At small strain and without sliding, a quasi-static test of a packing is the linear problem
``K u = f``: ``K`` is the stiffness matrix of the contact network (normal and tangential springs
with particle rotations, frictionless wall springs and the geometric stiffness of the normal
prestress), ``u`` the particle displacements and rotations (and free wall positions), ``f`` the
loads of the prescribed wall motion. Its solution is the quasi-static response including the
non-affine relaxation the kinematic solution (Eq. 13) misses (Section 3.4 of Qu et al. 2019).

* :mod:`.network`: the contact network of a packing or of a periodic cell, as data.
* :mod:`.assembly`: per-contact strain rows and the sparse stiffness matrix.
* :mod:`.blocks`: the same matrix as per-particle blocks (BSR), assembled in chunks, for the wall
  tests and the re-equilibration (:mod:`._kernels`: its compiled per-contact blocks).
* :mod:`.stability`: rattlers and floating rotations (what is removed before the solve).
* :mod:`.solve`: the sparse symmetric solves (SuperLU, Jacobi-CG, AMG-preconditioned CG).
* :mod:`.equilibrate`: static re-equilibration at new stiffnesses (before a retest).
* :mod:`.walltest`: the two wall tests (constant lateral stress, fixed lateral walls).
* :mod:`.tensor`: the full effective stiffness tensor (periodic cell or kinematic boundary).
* :mod:`.simulator`: :class:`LinearResponse`, the ``linear`` simulator plugin.
"""
