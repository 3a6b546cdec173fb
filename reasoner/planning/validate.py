"""Check a plan against the problem with unified-planning's sequential plan validator.

The planner's word is not taken for a plan's correctness or its cost: both come from
simulating the plan here.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import unified_planning.model as upm
from unified_planning.plans import ActionInstance, SequentialPlan
from unified_planning.shortcuts import PlanValidator

from reasoner.planning.actions import GroundAction

VALIDATOR = "sequential_plan_validator"


@dataclass(frozen=True)
class Validation:
    valid: bool
    cost: int | None
    reason: str = ""  # why it is invalid, for a person


def to_up_plan(problem: upm.Problem, actions: Sequence[GroundAction]) -> SequentialPlan:
    """A SequentialPlan over `problem`'s own actions and objects (names as in the PDDL)."""
    steps = []
    for a in actions:
        action = problem.action(a.name)
        steps.append(ActionInstance(action, tuple(problem.object(arg) for arg in a.args)))
    return SequentialPlan(steps, problem.environment)


def validate(problem: upm.Problem, actions: Sequence[GroundAction]) -> Validation:
    try:
        plan = to_up_plan(problem, actions)
    except Exception as err:  # unknown action or object name: the plan cannot be read
        return Validation(False, None, f"plan does not fit the problem: {err}")
    with PlanValidator(name=VALIDATOR, problem_kind=problem.kind) as validator:
        result = validator.validate(problem, plan)
    if result.status.name != "VALID":
        why = result.reason.name.lower() if result.reason is not None else "invalid"
        step = f" at {result.inapplicable_action}" if result.inapplicable_action else ""
        return Validation(False, None, f"{why}{step}")
    cost = None
    for value in (result.metric_evaluations or {}).values():
        cost = int(value.constant_value()) if hasattr(value, "constant_value") else int(value)
    return Validation(True, cost)
