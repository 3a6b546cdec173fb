"""What the robot can carry, as facts in the KB: a carry verdict per object class.

The verdict comes from the robot's hand and tray (``reasoner.execution.grasps``: which grasp fits a
geometry, what the tray takes, the arm's payload) applied to each class's typical geometry in the ontology
(``queries/class_geometry.rq``). They are written to ``graphs.CAPABILITY`` (replaced as a whole) and read
back by ``queries/carry_verdicts.rq``: the task builder plans nothing for a class the robot cannot carry
and says why.
"""
from __future__ import annotations

from dataclasses import dataclass

from pyoxigraph import Literal, NamedNode, Triple

from kb import graphs
from kb.queries import select
from kb.store import Store
from kb.vocab import RDF, XSD, individual, tidy

#: The robot of the simulated home (a PR2/Fetch-like one-armed base with a tray).
ROBOT = individual("robot/tidy-robot")


@dataclass(frozen=True)
class CarryVerdict:
    cls: str
    can_carry: bool
    grasp: str | None
    reason: str


def judge(shape: str, size: tuple[float, float, float], mass: float | None) -> CarryVerdict:
    """The verdict for one geometry (the class is filled in by the caller)."""
    from reasoner.execution.grasps import NoGrasp, can_carry, choose_grasp

    ok, why = can_carry(shape, size, 0.0 if mass is None else mass)
    try:
        grasp: str | None = choose_grasp(shape, size).kind.value
    except NoGrasp:
        grasp = None
    return CarryVerdict("", ok, grasp, why)


def assert_capabilities(store: Store, robot: NamedNode = ROBOT) -> list[CarryVerdict]:
    """Judge every class with a typical geometry and replace the capability graph with the verdicts."""
    verdicts, triples = [], [Triple(robot, RDF.type, tidy.Robot)]
    for r in select(store, "class_geometry").python_rows():
        v = judge(str(r["shape"] or "box"), (float(r["sx"]), float(r["sy"]), float(r["sz"])),  # type: ignore[arg-type]
                  None if r["mass"] is None else float(r["mass"]))  # type: ignore[arg-type]
        v = CarryVerdict(str(r["class"]), v.can_carry, v.grasp, v.reason)
        verdicts.append(v)
        node = individual(f"carry-verdict/{robot.value.rsplit('/', 1)[-1]}-{v.cls.rsplit('#', 1)[-1]}")
        triples += [Triple(node, RDF.type, tidy.CarryVerdict), Triple(node, tidy.forRobot, robot),
                    Triple(node, tidy.forClass, NamedNode(v.cls)),
                    Triple(node, tidy.canCarry, Literal("true" if v.can_carry else "false", datatype=XSD.boolean)),
                    Triple(node, tidy.verdictReason, Literal(v.reason))]
        if v.grasp:
            triples.append(Triple(node, tidy.graspKind, Literal(v.grasp)))
    store.replace_graph(graphs.CAPABILITY, triples)
    return verdicts


def cannot_carry(store: Store) -> dict[str, str]:
    """Class IRI -> why the robot cannot carry it, from the KB's verdicts."""
    return {str(r["class"]): str(r["reason"] or "") for r in select(store, "carry_verdicts").python_rows()
            if not r["canCarry"]}


__all__ = ["ROBOT", "CarryVerdict", "judge", "assert_capabilities", "cannot_carry"]
