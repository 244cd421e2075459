r"""Feasibility of the sliding surface: is :math:`\tilde\Lambda` uniformly positive, and which gains are.

Theorem ``thm_tracking`` needs Assumption ``asm_positive_Lambda_Tracking``:

.. math::
    \tilde\Lambda(q, \tilde q, \tilde\eta) =
    \Phi_q T(q) \Phi_\eta^\top + \Phi_\eta T(q)^\top \Phi_q^\top \succ \varepsilon I
    \quad (\texttt{def:Lambda\_tilde}),

for every state the arm reaches; for a linear surface :math:`\sigma = K\tilde q + \tilde\eta`
it is :math:`K T(q) + T(q)^\top K^\top`, a function of the configuration through the inertia.
The margin :math:`\varepsilon` is the rate of the reaching phase: in Theorem 1's proof
(``inequarity_dot_U``) :math:`\dot U \le -\varepsilon c^2 U^{2\rho}/a^2`, so sigma reaches zero
within :math:`a^2 U(\sigma_0)^{1 - 2\rho}/(\varepsilon c^2)`.

* :func:`check_surface` -> :class:`FeasibilityResult`: sampled worst case, local
  minimisation, certified lower bound where one can be had.
* :func:`search_gains` -> :class:`GainSearchResult`: the gain K (and factor) with the
  largest worst-case margin per unit gain, scaled to the control rate.
* :func:`parse_gains` / :func:`format_gains`: the text form of K on the command line.
* :class:`CheckBudget`, :class:`SearchBudget` (:mod:`.budget`): what a check or a search may spend;
  :class:`GainGoal` (:mod:`.goal`): what a search asks of the gains.

Modules: :mod:`.region` (the joint box, joints that do not move M), :mod:`.evaluation`
(batched Lambda~), :mod:`.inertia_bounds` (rigorous bounds of M and dM/dq),
:mod:`.certificate` (lower bounds), :mod:`.check`, :mod:`.cutting_plane` (the max-min
problem as linear programs), :mod:`.search` (its result in :mod:`.search_result`), :mod:`.gains_text`.

Nothing is re-exported here: import each name from the module that defines it (docs/architecture.md,
"Public names").
"""
