r"""The compiled kernels of the control step, one module per concern (numba, no allocation).

==========================  ===========================================================================
module                      what
==========================  ===========================================================================
``layout``                  workspaces from one field specification: storage, views, row counts
``workspace``               :data:`~pbsmc_robot.kernels.workspace.LAW`, the laws' workspace (fields)
``status``                  the status bits and step flags
``potentials``              the potential record (``kind, k, r, s, alpha, beta``) and :math:`\nabla U`
``eigen``                   cyclic Jacobi, warm-started (M, :math:`\tilde\Lambda`)
``momentum``                ``Definition_T``, ``Square_PH_sys``: T, R, Z, D, eta, eta~
``equations``               ``def:Lambda_tilde``, ``Feedback_v``, ``lem_genKPES``, ``Feedback_Org2Err``
``tracking``                what both laws share: the configuration record, bases, guard, limits, commit
``pbsmc``                   the PBSMC law's entry points (explicit and implicit)
``kpes``                    the KPES law's entry points
``implicit/``               the implicit reaching step: the metric and one solver per potential
==========================  ===========================================================================

Importing this package loads nothing; import the modules.
"""
