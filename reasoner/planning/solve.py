"""Engine selection and solving through unified-planning.

The PDDL files are the source of truth: they are read back with `PDDLReader` and handed to
an engine, so what a planner solves is exactly what was written. Small tasks are solved
optimally (Fast Downward, A* with LM-cut) within a time budget; larger ones, or optimal runs
that exceed the budget, with LAMA's cost-aware greedy search. ENHSP, a planner of another
family, reads the same files (`second_opinion`), which keeps the PDDL portable.
"""
from __future__ import annotations

import contextlib
import enum
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import unified_planning.model as upm
from unified_planning.engines import PlanGenerationResultStatus as UPStatus
from unified_planning.io import PDDLReader
from unified_planning.shortcuts import MinimizeActionCosts, OneshotPlanner, get_environment

from reasoner.planning import explain, pddl
from reasoner.planning.actions import GroundAction
from reasoner.planning.problem import TidyTask
from reasoner.planning.shortcut import shortcut
from reasoner.planning.validate import validate

OPTIMAL = "fast-downward-opt"
SATISFICING = "fast-downward"
SECOND = "enhsp-opt"  # A* with an admissible heuristic: its cost must match FD-opt

# LAMA's cost-aware iteration (the second one of seq-sat-lama-2011, as a one-shot search).
# `lama-first`, the UP default, searches with unit costs and would happily put the bottle on
# the dining table because that saves opening the fridge.
LAMA_COST_AWARE = (
    "let(hlm,eval_modify_costs(landmark_sum(lm_reasonable_orders_hps(lm_rhw()),pref=false),"
    "cost_type=plusone),let(hff,eval_modify_costs(ff(),cost_type=plusone),"
    "lazy_greedy([hff,hlm],preferred=[hff,hlm],reopen_closed=false)))"
)

#: Up to this task size (sum over items of their candidate spots) the optimal planner is
#: tried first. Measured (benchmarks/planning.py, 2-core dev box): sizes 9-18 (3-7 items)
#: solve optimally in < 0.4 s, 21 (8 items) in ~5 s, 24 in ~18 s, 27 times out at 60 s.
OPTIMAL_MAX_SIZE = 18
OPTIMAL_BUDGET_S = 20.0
SATISFICING_BUDGET_S = 60.0


class PlanStatus(enum.Enum):
    SOLVED_OPTIMALLY = "solved optimally"
    SOLVED_SATISFICING = "solved"
    UNSOLVABLE = "unsolvable"
    TIMEOUT = "timeout"
    UNSUPPORTED = "unsupported"
    ERROR = "error"

    @property
    def solved(self) -> bool:
        return self in (PlanStatus.SOLVED_OPTIMALLY, PlanStatus.SOLVED_SATISFICING)


@dataclass
class PlanResult:
    status: PlanStatus
    engine: str
    actions: list[GroundAction] = field(default_factory=list)
    cost: int | None = None
    time_s: float = 0.0
    explanation: str = ""  # why there is no plan, or why the plan is not trusted
    log: str = ""

    @property
    def solved(self) -> bool:
        return self.status.solved

    def ipc_text(self) -> str:
        lines = [a.ipc() for a in self.actions]
        if self.solved:
            lines.append(f"; cost = {self.cost} (general cost)")
        else:
            lines.append(f"; {self.status.value}: {self.explanation}")
        return "\n".join(lines) + "\n"


def _integer(value: Fraction | int | float, what: str) -> int:
    if Fraction(value).denominator != 1:
        raise ValueError(f"{what} must be an integer for Fast Downward, got {value}")
    return int(value)


def with_integer_costs(problem: upm.Problem) -> upm.Problem:
    """The same problem with the cost functions typed as unbounded integers.

    PDDLReader types every function as real, which makes Fast Downward engines unable to
    "establish" that they can solve it (REAL_NUMBERS_IN_ACTIONS_COST). A bounded integer
    type breaks engine selection in a different way, so the type is IntType() with no bounds.
    """
    env = problem.environment
    em, tm = env.expression_manager, env.type_manager
    swapped: dict[upm.Fluent, upm.Fluent] = {}
    out = upm.Problem(problem.name, env)
    for f in problem.fluents:
        if f.type.is_real_type():
            swapped[f] = upm.Fluent(f.name, tm.IntType(), f.signature, env)
        new = swapped.get(f, f)
        default = problem.fluents_defaults.get(f)
        if f in swapped:
            # place-cost is written only for candidate pairs; `place` needs (candidate o s),
            # so the others never count. A default keeps engines from seeing undefined values.
            default = em.Int(0 if default is None
                             else _integer(default.constant_value(), f"default of {f.name}"))
        out.add_fluent(new, default_initial_value=default)
    out.add_objects(problem.all_objects)
    out.add_actions(problem.actions)

    def convert(expr: upm.FNode) -> upm.FNode:
        if expr.is_fluent_exp() and expr.fluent() in swapped:
            return em.FluentExp(swapped[expr.fluent()], expr.args)
        if expr.is_real_constant():
            return em.Int(_integer(expr.constant_value(), "action cost"))
        if expr.is_int_constant():
            return expr
        if expr.args:
            raise ValueError(f"unexpected action cost expression {expr}")
        return expr

    for key, value in problem.explicit_initial_values.items():
        if key.is_fluent_exp() and key.fluent() in swapped:
            out.set_initial_value(convert(key),
                                  em.Int(_integer(value.constant_value(), str(key))))
        else:
            out.set_initial_value(key, value)
    for goal in problem.goals:
        out.add_goal(goal)
    for metric in problem.quality_metrics:
        if isinstance(metric, MinimizeActionCosts):
            costs = {a: convert(c) for a, c in metric.costs.items()}
            default = convert(metric.default) if metric.default is not None else None
            out.add_quality_metric(MinimizeActionCosts(costs, default, env))
        else:
            out.add_quality_metric(metric)
    return out


def load_problem(domain_file: Path, problem_file: Path) -> upm.Problem:
    problem = PDDLReader().parse_problem(str(domain_file), str(problem_file))
    return with_integer_costs(problem)


_STATUS = {
    UPStatus.SOLVED_OPTIMALLY: PlanStatus.SOLVED_OPTIMALLY,
    UPStatus.SOLVED_SATISFICING: PlanStatus.SOLVED_SATISFICING,
    UPStatus.UNSOLVABLE_PROVEN: PlanStatus.UNSOLVABLE,
    UPStatus.UNSOLVABLE_INCOMPLETELY: PlanStatus.UNSOLVABLE,
    UPStatus.TIMEOUT: PlanStatus.TIMEOUT,
    UPStatus.UNSUPPORTED_PROBLEM: PlanStatus.UNSUPPORTED,
}


def _engine_params(engine: str) -> dict[str, str]:
    if engine == SATISFICING:
        return {"fast_downward_search_config": LAMA_COST_AWARE}
    return {}


def solve_problem(problem: upm.Problem, engine: str, timeout_s: float | None = None) -> PlanResult:
    """Run one engine; the plan is validated and its cost computed by the validator."""
    get_environment().credits_stream = None  # engines print a banner otherwise
    start = time.perf_counter()
    with warnings.catch_warnings():
        # Raised when UP cannot prove support; the kinds we write are all supported.
        warnings.simplefilter("ignore", UserWarning)
        # Fast Downward's driver writes its translation (output.sas) into the working directory: two
        # planners run from one directory (two tidykb processes, a benchmark beside the tests) would read
        # each other's. Each run gets a private one.
        with tempfile.TemporaryDirectory(prefix="tidykb-plan-") as scratch, contextlib.chdir(scratch), \
                OneshotPlanner(name=engine, params=_engine_params(engine)) as planner:
            up_result = planner.solve(problem, timeout=timeout_s)
    elapsed = time.perf_counter() - start
    status = _STATUS.get(up_result.status, PlanStatus.ERROR)
    log = "\n".join(m.message for m in up_result.log_messages or [])
    if up_result.plan is None or not status.solved:
        if status.solved:
            status = PlanStatus.ERROR
        return PlanResult(status, engine, time_s=elapsed, log=log)
    actions = [GroundAction(ai.action.name, tuple(p.object().name for p in ai.actual_parameters))
               for ai in up_result.plan.actions]
    check = validate(problem, actions)
    if not check.valid:
        return PlanResult(PlanStatus.ERROR, engine, actions, None, elapsed,
                          f"{engine} returned an invalid plan: {check.reason}", log)
    if status is PlanStatus.SOLVED_SATISFICING:
        shorter = shortcut(actions)
        if shorter != actions:
            better = validate(problem, shorter)
            if better.valid and better.cost is not None and check.cost is not None and better.cost <= check.cost:
                log += f"\nshortcut: {len(actions)} -> {len(shorter)} steps, cost {check.cost} -> {better.cost}"
                actions, check = shorter, better
    return PlanResult(status, engine, actions, check.cost, elapsed, log=log)


def select_engine(task: TidyTask, optimal_max_size: int = OPTIMAL_MAX_SIZE) -> str:
    return OPTIMAL if task.size <= optimal_max_size else SATISFICING


@dataclass
class PlanOutput:
    result: PlanResult
    names: pddl.NameMap
    domain_file: Path
    problem_file: Path
    plan_file: Path


def plan_task(task: TidyTask, out_dir: Path, *, engine: str | None = None,
              optimal_max_size: int = OPTIMAL_MAX_SIZE,
              optimal_budget_s: float = OPTIMAL_BUDGET_S,
              satisficing_budget_s: float = SATISFICING_BUDGET_S) -> PlanOutput:
    """Write domain.pddl, problem.pddl and plan.txt under `out_dir` and solve.

    engine None selects by size; an optimal run that exceeds its budget falls back to
    satisficing. An unsolvable task carries an explanation taken from the task itself.
    """
    domain_file = pddl.write_domain(out_dir)
    problem_file = out_dir / "problem.pddl"
    names = pddl.write_problem(task, problem_file)
    problem = load_problem(domain_file, problem_file)

    chosen = engine or select_engine(task, optimal_max_size)
    budget = optimal_budget_s if chosen == OPTIMAL else satisficing_budget_s
    result = solve_problem(problem, chosen, budget)
    if result.status is PlanStatus.TIMEOUT and chosen == OPTIMAL and engine is None:
        spent = result.time_s
        result = solve_problem(problem, SATISFICING, satisficing_budget_s)
        result.time_s += spent
        result.engine = f"{SATISFICING} (after {OPTIMAL} timed out)"
    if result.status is PlanStatus.UNSOLVABLE:
        result.explanation = explain.explain(task) or "no plan exists (no simple cause found)"
    plan_file = out_dir / "plan.txt"
    plan_file.write_text(result.ipc_text())
    return PlanOutput(result, names, domain_file, problem_file, plan_file)


def second_opinion(domain_file: Path, problem_file: Path,
                   timeout_s: float | None = 60.0) -> PlanResult:
    """Solve the written files with ENHSP (optimal), to show the PDDL is not Fast Downward-specific."""
    return solve_problem(load_problem(domain_file, problem_file), SECOND, timeout_s)
