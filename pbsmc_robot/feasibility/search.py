r"""``search_gains``: the surface gain K (and the factor) with the best worst-case margin.

For a linear surface the margin :math:`\varepsilon(K) = \min_q \lambda_{\min}(K T(q) + T(q)^\top K^\top)`
is concave and positively homogeneous in K. So the search works on the *direction* of K:

1. **Direction.** Maximise :math:`\varepsilon/\|K\|_2` (``objective="norm"``, the margin per
   unit gain) or :math:`\varepsilon/\max_q\lambda_{\max}(\tilde\Lambda)` (``"rate"``, the margin
   per unit of the fastest reaching rate) over K of the requested structure, on a Sobol sample
   of the region (:class:`~pbsmc_robot.feasibility.cutting_plane.MarginProgram`), from the
   guesses :math:`I`, :math:`T(q_m)^{-1}` at the middle of the joint range and its diagonal;
   then, in up to ``exchange_rounds`` rounds, minimise :math:`\lambda_{\min}` locally from the
   worst samples, add what it finds to the sample set and solve again.
2. **Factor** (``factor=None``). For every factor and every K,
   :math:`\lambda_{\min}(\tilde\Lambda(q)) \le 2 v^\top K T v \le 2\|K\|_2/\sqrt{\lambda_{\max}(M(q))}`
   (v the right singular vector of the smallest singular value of T), with equality for the
   symmetric factor and :math:`K = kI`. So for ``"norm"`` the symmetric factor with
   :math:`K = kI` is optimal for every arm, and is taken in closed form; the Cholesky factor is
   still searched and reported beside it. For ``"rate"`` both are searched and the larger
   margin per rate wins.
3. **Scale.** With ``required_margin`` the direction is scaled to meet it with the least gain
   (homogeneity); otherwise so that the fastest mode, about
   :math:`\max(\lambda_{\max}(\tilde\Lambda), \rho(K T))`, is ``step_ratio`` times the control rate.
4. **Backing.** The final K is checked by :func:`~pbsmc_robot.feasibility.check.check_surface` on a
   sample set independent of the search's (another Sobol scrambling, twice as dense), with
   local minimisation and a certificate attempt: that :class:`FeasibilityResult` is the claim.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from pbsmc_robot.exceptions import ModelError, ParameterError
from pbsmc_robot.feasibility import evaluation as ev
from pbsmc_robot.feasibility.budget import CheckBudget, SearchBudget
from pbsmc_robot.feasibility.certificate import StopReason
from pbsmc_robot.feasibility.check import check_surface, refine_minima
from pbsmc_robot.feasibility.cutting_plane import STRUCTURES, MarginProgram
from pbsmc_robot.feasibility.goal import GainGoal
from pbsmc_robot.feasibility.modes import SurfaceModes, surface_modes
from pbsmc_robot.feasibility.region import JointRegion, joint_region
from pbsmc_robot.feasibility.result import FeasibilityResult
from pbsmc_robot.feasibility.search_result import FactorCandidate, GainSearchResult
from pbsmc_robot.model import RobotModel
from pbsmc_robot.surfaces import LinearSurface
from pbsmc_robot.transform import FACTORS, MomentumTransform

DEFAULT_POLICY = "objective 'rate', diagonal K, the factor with the larger margin per rate"
"""How :func:`search_gains` and the apps' default gains (``pbsmc_apps.studies.defaults``) choose K by default: the
margin of Lambda~ per unit of the fastest mode is maximised, which keeps the slowest and fastest
modes close (``"norm"`` maximises the margin per unit ||K|| and leaves heavy joints slow)."""

_OPTIMALITY = (
    "for every factor and every K, lambda_min(Lambda~(q)) <= 2||K||_2/sqrt(lambda_max(M(q))), with equality "
    "for the symmetric factor and K = kI"
)


def _direction(
    robot: RobotModel,
    region: JointRegion,
    factor: str,
    structure: str,
    objective: str,
    n_samples: int,
    seed: int,
    exchange_rounds: int,
    deadline: float | None,
) -> tuple[np.ndarray, float, float, str, bool]:
    """Best gain direction on the search's own samples: K, sampled value, upper bound, method, timed out.

    Without ``deadline`` nothing here reads the clock: the direction depends only on the inputs.
    """
    n = robot.nv
    if factor == "symmetric" and objective == "norm":
        return np.eye(n), math.nan, math.nan, f"closed form K = kI ({_OPTIMALITY})", False
    U = ev.sobol_unit(region.dim, n_samples, seed)
    tangents = region.tangent(region.from_unit(U))
    T = ev.factors(robot, ev.configurations(robot, region, tangents), factor)
    program = MarginProgram(structure, objective, n)
    program.add_samples(T)
    middle = region.configuration(robot, region.middle)
    R = MomentumTransform(robot, factor).factor_at(middle).T_inv
    T_mid = MomentumTransform(robot, factor).factor_at(middle).T
    guesses = [np.eye(n), R, np.diag(np.diag(R)), np.diag(1.0 / np.abs(np.diag(T_mid)))]
    # With a time limit, leave a fifth of the time for the exchange rounds.
    first_deadline = None
    if deadline is not None:
        now = time.perf_counter()
        first_deadline = now + 0.8 * (deadline - now)
    solution = program.solve(guesses, first_deadline)
    timed_out = solution.status == "time limit"
    lps = solution.iterations
    added = 0
    rounds = 0
    for rounds in range(1, exchange_rounds + 1):
        if deadline is not None and time.perf_counter() > deadline:
            timed_out = True
            break
        # A fresh block of samples (another scrambling) and local minima from both blocks:
        # the LP flattens the worst samples, so narrow dips between them are looked for here.
        U_new = ev.sobol_unit(region.dim, n_samples, seed + 1000 + rounds)
        fresh = region.tangent(region.from_unit(U_new))
        T_new = ev.factors(robot, ev.configurations(robot, region, fresh), factor)
        lam_new = np.linalg.eigvalsh(ev.linear_lambda(solution.K, T_new))[:, 0]
        lam_old = program.evaluate(solution.K)[0]
        starts = np.concatenate(
            [tangents[ev.spread_worst(region.to_unit(tangents), lam_old, 8)], fresh[ev.spread_worst(U_new, lam_new, 8)]]
        )
        values, points = refine_minima(robot, region, solution.K, factor, starts)
        threshold = solution.value - 1e-4 * abs(solution.value)
        dips = points[values < threshold]
        low_new = np.argsort(lam_new)[:256]
        low_new = low_new[lam_new[low_new] < threshold]
        if dips.shape[0] == 0 and low_new.size == 0:
            break
        program.add_samples(
            np.concatenate([ev.factors(robot, ev.configurations(robot, region, dips), factor), T_new[low_new]])
        )
        tangents = np.concatenate([tangents, dips, fresh[low_new]])
        added += dips.shape[0] + low_new.size
        solution = program.solve([solution.K] + guesses, deadline)
        timed_out = timed_out or solution.status == "time limit"
        lps += solution.iterations
    method = (
        f"cutting-plane LPs (HiGHS) over {U.shape[0]} Sobol states (seed {seed}) + {added} states from "
        f"{rounds} exchange round(s) (fresh blocks and local minima), {lps} LPs, {solution.status}; "
        f"sampled objective {solution.value:.6g}, LP upper bound {solution.upper_bound:.6g}"
        + ("; stopped by the time limit" if timed_out else "")
    )
    return solution.K, solution.value, solution.upper_bound, method, timed_out


@dataclass(frozen=True)
class _SearchOptions:
    """The options of one :func:`search_gains` call (its ``Args``), checked, and its deadline.

    Attributes:
        deadline: ``time.perf_counter()`` value at which the search stops, from ``time_budget``
            (None without one: nothing then reads the clock to decide).
        budget: The :class:`~pbsmc_robot.feasibility.budget.SearchBudget` the counts come from.
        The others: as :func:`search_gains` documents them.
    """

    factor: str | None
    structure: str
    objective: str
    control_rate: float
    step_ratio: float
    required_margin: float | None
    n_samples: int
    n_check: int
    seed: int
    exchange_rounds: int
    time_budget: float | None
    deadline: float | None
    budget: SearchBudget

    @classmethod
    def checked(
        cls, start: float, factor: str | None, structure: str, control_rate: float, goal: object, budget: object
    ) -> _SearchOptions:
        """The options of a search started at ``start`` (``time.perf_counter()``), in the order of ``Raises``.

        Raises:
            ParameterError: Unknown factor or structure; a non-positive rate; a goal that is not a
                GainGoal or a budget that is not a SearchBudget.
        """
        if factor is not None and factor not in FACTORS:
            raise ParameterError(f"factor must be one of {FACTORS} or None (the search chooses), got {factor!r}")
        if structure not in STRUCTURES:
            raise ParameterError(f"structure must be one of {STRUCTURES}, got {structure!r}")
        if not (control_rate > 0 and math.isfinite(control_rate)):
            raise ParameterError(f"control_rate must be a positive number, got {control_rate!r}")
        goal = GainGoal() if goal is None else goal
        if not isinstance(goal, GainGoal):
            raise ParameterError(f"goal must be a GainGoal or None, got {type(goal).__name__}")
        budget = SearchBudget() if budget is None else budget
        if not isinstance(budget, SearchBudget):
            raise ParameterError(f"budget must be a SearchBudget or None, got {type(budget).__name__}")
        time_budget = budget.time_budget
        return cls(
            factor=factor, structure=structure, objective=goal.objective, control_rate=control_rate,
            step_ratio=goal.step_ratio, required_margin=goal.required_margin, n_samples=budget.n_samples,
            n_check=budget.n_check, seed=budget.seed, exchange_rounds=budget.exchange_rounds,
            time_budget=time_budget, deadline=None if time_budget is None else start + float(time_budget),
            budget=budget,
        )  # fmt: skip


def _search_factors(
    robot: RobotModel, region: JointRegion, opts: _SearchOptions
) -> tuple[list[FactorCandidate], dict[str, FeasibilityResult], bool]:
    """Steps 1 and 2 for each factor: the best direction, checked on ``n_check`` independent states (seed + 1).

    The factors are the one asked for, else ``"symmetric"`` then ``"cholesky"``.

    Returns:
        One :class:`FactorCandidate` per factor, the check of each direction by factor name
        (no certificate), and whether the time limit stopped a search.
    """
    factors = [opts.factor] if opts.factor is not None else ["symmetric", "cholesky"]
    deadline = opts.deadline
    candidates: list[FactorCandidate] = []
    checks: dict[str, FeasibilityResult] = {}
    timed_out = False
    for k, name in enumerate(factors):
        t0 = time.perf_counter()
        # With a time limit, keep a quarter of what is left for each later factor and the final check.
        share = None if deadline is None else t0 + (deadline - t0) * (0.75 if k == len(factors) - 1 else 0.4)
        K_dir, value, upper, method, stopped = _direction(
            robot, region, name, opts.structure, opts.objective, opts.n_samples, opts.seed, opts.exchange_rounds, share
        )
        timed_out = timed_out or stopped
        backing = CheckBudget(n_samples=opts.n_check, seed=opts.seed + 1)
        check = check_surface(robot, LinearSurface(K_dir), name, region, certify=False, budget=backing)
        checks[name] = check
        candidates.append(
            FactorCandidate(
                factor=name,
                K=K_dir,
                feasible=check.feasible,
                normalized_margin=check.margin / float(np.linalg.norm(K_dir, 2)),
                margin_per_rate=check.margin / check.fastest_mode,
                sampled_value=value,
                upper_bound=upper,
                method=method,
                time_s=time.perf_counter() - t0,
            )
        )
    return candidates, checks, timed_out


def _choose_factor(candidates: list[FactorCandidate], opts: _SearchOptions) -> tuple[FactorCandidate, str]:
    r"""Step 2: the best candidate for the objective, and why it was taken.

    The score is :math:`\varepsilon/\|K\|_2` for ``"norm"``, :math:`\varepsilon`/fastest mode for
    ``"rate"``; the reason is "as asked" when the caller fixed the factor, else the scores.
    """
    objective = opts.objective
    score = (lambda c: c.normalized_margin) if objective == "norm" else (lambda c: c.margin_per_rate)
    best = max(candidates, key=score)
    label = "eps/||K||_2" if objective == "norm" else "eps/speed bound"
    if opts.factor is not None:
        return best, f"{opts.factor}, as asked"
    others = ", ".join(f"{c.factor} {score(c):.4g}" for c in candidates if c is not best)
    reason = f"{best.factor} has the larger worst-case {label}: {score(best):.4g} (vs {others})"
    if objective == "norm" and best.factor == "symmetric":
        reason += f"; no gain of any factor can do better: {_OPTIMALITY}"
    return best, reason


def _scale(direction: np.ndarray, direction_check: FeasibilityResult, opts: _SearchOptions) -> tuple[np.ndarray, str]:
    r"""Step 3: the gain ``(nv, nv)`` along ``direction`` and how it was scaled.

    :math:`\varepsilon` is positively homogeneous in K, so the scale meets ``required_margin``
    (1/s) with the least gain when the direction's margin is positive; otherwise it puts the
    fastest mode at ``step_ratio`` times ``control_rate`` (Hz).
    """
    required_margin, step_ratio, control_rate = opts.required_margin, opts.step_ratio, opts.control_rate
    if required_margin is not None and direction_check.margin > 0:
        scale = required_margin / direction_check.margin
        how_scaled = f"scaled to meet the required margin {required_margin:g} 1/s with the least gain"
    else:
        scale = step_ratio * control_rate / direction_check.fastest_mode
        how_scaled = (
            f"scaled so that the speed bound max(lambda_max(Lambda~), rho(K T)) is {step_ratio:g} x the "
            f"{control_rate:g} Hz control rate"
        )
    return direction * scale, how_scaled


def _verdict(
    final: FeasibilityResult,
    factor: str,
    direction_margin: float,
    modes: SurfaceModes,
    timed_out: bool,
    opts: _SearchOptions,
) -> tuple[str, float, bool]:
    """Step 4 in words: the verdict line from the backing check ``final``.

    Returns:
        The verdict, the fastest mode ratio (fastest mode, 1/s, times the control period, s) and
        whether it is too fast (above ``step_ratio``).
    """
    step_ratio, control_rate, required_margin = opts.step_ratio, opts.control_rate, opts.required_margin
    fastest = final.fastest_mode
    ratio = fastest / control_rate
    too_fast = ratio > step_ratio * (1.0 + 1e-3)  # to rounding: the scale is set from the same samples
    if not final.feasible:
        verdict = (
            f"INFEASIBLE: no {opts.structure} gain found with Lambda~ > 0 over the region for the {factor} factor; "
            f"best margin {final.margin:.6g} 1/s at the worst pose below"
        )
    elif too_fast:
        verdict = (
            f"too fast: the speed bound max(lambda_max(Lambda~), rho(K T)) {fastest:.4g} 1/s is {ratio:.3g} x the "
            f"{control_rate:g} Hz rate, above the allowed {step_ratio:g}; run the controller at "
            f"{fastest / step_ratio:.4g} Hz or more, or ask for a smaller margin"
        )
    else:
        at_bound = abs(ratio - step_ratio) <= 1e-3 * step_ratio  # the scale put it there (no required margin)
        where = "the largest allowed, K is scaled to it" if at_bound else f"under the allowed {step_ratio:g}"
        verdict = (
            f"feasible, margin {final.margin:.6g} 1/s; speed bound max(lambda_max(Lambda~), rho(K T)) "
            f"{fastest:.4g} 1/s = {ratio:.3g} x the {control_rate:g} Hz rate, {where} (no surface mode is faster)"
        )
    if required_margin is not None and direction_margin <= 0:
        verdict += f"; the required margin {required_margin:g} cannot be met"
    if modes.slow:
        verdict += f"; {modes.slow_reason}"
    if timed_out:
        verdict += (
            f"; stopped at the time limit of {opts.time_budget:g} s, so the result depends on this machine's speed "
            "(no time_budget: a deterministic search)"
        )
    return verdict, ratio, bool(too_fast)


def _backed_result(
    robot: RobotModel,
    region: JointRegion,
    best: FactorCandidate,
    reason: str,
    candidates: list[FactorCandidate],
    direction_check: FeasibilityResult,
    timed_out: bool,
    opts: _SearchOptions,
    start: float,
) -> GainSearchResult:
    """Steps 3 and 4: scale the chosen direction, check it independently (with a certificate), say so.

    ``direction_check`` is the uncertified check of ``best``'s direction; ``timed_out`` whether the
    time limit stopped the direction search; ``start`` the ``time.perf_counter()`` of the call.
    """
    K, how_scaled = _scale(best.K, direction_check, opts)
    remaining = None if opts.deadline is None else max(opts.deadline - time.perf_counter(), 1e-3)
    final = check_surface(
        robot, LinearSurface(K), best.factor, region,
        budget=CheckBudget(n_samples=opts.n_check, seed=opts.seed + 1, time_budget=remaining),
    )  # fmt: skip
    timed_out = timed_out or final.certificate.stop is StopReason.TIME_LIMIT
    modes = surface_modes(robot, region, K, best.factor, seed=opts.seed + 2)
    fastest = final.fastest_mode
    verdict, ratio, too_fast = _verdict(final, best.factor, direction_check.margin, modes, timed_out, opts)
    K.setflags(write=False)
    method = (
        f"{best.method}; {how_scaled}; margin from an independent check ({final.method}); "
        f"certificate: {final.status_text}"
    )
    return GainSearchResult(
        K=K,
        factor=best.factor,
        structure=opts.structure,
        objective=opts.objective,
        feasibility=final,
        normalized_margin=final.margin / float(np.linalg.norm(K, 2)),
        margin_per_rate=final.margin / fastest,
        fastest_mode=fastest,
        control_rate=float(opts.control_rate),
        step_ratio=float(opts.step_ratio),
        fastest_mode_ratio=ratio,
        too_fast=bool(too_fast),
        verdict=verdict,
        factor_reason=reason,
        method=method,
        candidates=tuple(candidates),
        time_s=time.perf_counter() - start,
        modes=modes,
        stopped_by_time_limit=timed_out,
        budget=opts.budget,
    )


def search_gains(
    robot: RobotModel,
    factor: str | None = None,
    structure: str = "diagonal",
    *,
    control_rate: float = 1000.0,
    region: JointRegion | tuple[np.ndarray, np.ndarray] | None = None,
    goal: GainGoal | None = None,
    budget: SearchBudget | None = None,
) -> GainSearchResult:
    r"""Find surface gains K with :math:`\tilde\Lambda \succ \varepsilon I` over the region (module docstring).

    Args:
        robot: The arm.
        factor: ``"cholesky"``, ``"symmetric"``, or None to let the search choose (and say why).
        structure: ``"scalar"`` (kI), ``"diagonal"``, ``"lower"`` (lower-triangular) or ``"full"``.
        control_rate: Sampling rate of the controller, Hz.
        region: Joint region (see :func:`check_surface`); default the URDF limits.
        goal: The objective, the bound ``step_ratio`` on :attr:`GainSearchResult.fastest_mode_ratio`
            (the fastest mode over the backing check's samples times :math:`1/f_c`; ``too_fast``
            says when it is exceeded) and an optional ``required_margin``
            (:class:`~pbsmc_robot.feasibility.goal.GainGoal`); default :data:`DEFAULT_POLICY`.
        budget: The search's and the backing check's samples, the seed, the exchange rounds and an
            optional time limit (:class:`~pbsmc_robot.feasibility.budget.SearchBudget`); default its
            defaults. Without a time limit the result depends only on the arm, the options and the
            budget: the same on a loaded machine as on an idle one.

    Returns:
        A :class:`GainSearchResult`. An infeasible request (no K of the structure found) is a
        result with ``feasible`` False, the best margin and its worst pose, not an exception.

    Raises:
        ModelError: ``robot`` is not a RobotModel.
        ParameterError: Unknown factor or structure; a non-positive rate; a goal or budget of
            another type.
    """
    start = time.perf_counter()
    if not isinstance(robot, RobotModel):
        raise ModelError(f"search_gains needs a RobotModel, got {type(robot).__name__}")
    opts = _SearchOptions.checked(start, factor, structure, control_rate, goal, budget)
    if not isinstance(region, JointRegion):
        region = joint_region(robot, region)
    candidates, checks, timed_out = _search_factors(robot, region, opts)  # 1. directions
    best, reason = _choose_factor(candidates, opts)  # 2. factor
    return _backed_result(robot, region, best, reason, candidates, checks[best.factor], timed_out, opts, start)
