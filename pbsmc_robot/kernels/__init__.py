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
``limits``                  the torque and rate limits' rule (:func:`~pbsmc_robot.kernels.limits.clamp_torque`)
``tracking``                what both laws share: the configuration record (with the law), bases, guard, commit
``pbsmc``                   the PBSMC law (explicit and implicit), inlined into the entries
``kpes``                    the KPES law, inlined into the entries
``entries``                 the compiled entries of a step, one body for both laws, on the workspace record
``implicit/``               the implicit reaching step: the metric and one solver per potential
==========================  ===========================================================================

Importing this package loads nothing; import the modules.
"""
