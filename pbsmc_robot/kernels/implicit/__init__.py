r"""The implicit (proximal) reaching step, compiled: one module per solver.

=================  ==========================================================================
module             what
=================  ==========================================================================
``workspace``      :data:`IMPLICIT`, the step's fields (one purpose each)
``step``           :func:`positive_metric`, :func:`proximal_solve`, :func:`proximal_step`
``norm2``          ``NormPotential(k, r, 2)``: the eigenbasis and one scalar root
``box``            the box QP; ``L1L2Potential`` and ``NormPotential(k, 1, 1)``
``roots``          ``NormPotential`` with s = 1 (r > 1) or s = inf: box QPs under a scalar root
``general_s``      ``NormPotential`` with other s: Newton on power proxes under a scalar root
``linalg``         Cholesky, spectral products, norms
=================  ==========================================================================

The maths: :mod:`pbsmc_robot.implicit` and docs/math.md, "The implicit reaching step".

Nothing is re-exported here: import each name from the module that defines it (docs/architecture.md,
"Public names").
"""
