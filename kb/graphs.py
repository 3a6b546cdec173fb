"""Named graphs: one per kind of knowledge, so each can be replaced or removed as a whole."""
from __future__ import annotations

import re

from pyoxigraph import NamedNode

BASE = "https://w3id.org/tidykb/"
GRAPH_BASE = BASE + "graph/"

ONTOLOGY = NamedNode(GRAPH_BASE + "ontology")
SHAPES = NamedNode(GRAPH_BASE + "shapes")
SEMANTIC_MAP = NamedNode(GRAPH_BASE + "semantic-map")
PLACEMENT = NamedNode(GRAPH_BASE + "placement")
COMMONSENSE = NamedNode(GRAPH_BASE + "commonsense")
# Free space and goal poses of the latest tidy task (reasoner.semantic.goal_poses), replaced per task.
FREE_SPACE = NamedNode(GRAPH_BASE + "free-space")
# What the robot can carry (reasoner.planning.capability), derived from the ontology's class geometry.
CAPABILITY = NamedNode(GRAPH_BASE + "capability")
EPISODIC_PREFIX = GRAPH_BASE + "episodic/"
# `tidykb load data.ttl` with no --graph: the triples go to a graph named after the file.
FILE_PREFIX = GRAPH_BASE + "file/"
# Writes go to a staging graph first and are moved into place in one update (see kb.store).
STAGING_PREFIX = GRAPH_BASE + "staging/"
# Graphs being bulk-loaded, so that a load cut short by a crash is undone (kb.backends.oxigraph_store).
JOURNAL = NamedNode(STAGING_PREFIX + "journal")

# Short names accepted wherever a graph is named on the command line.
ALIASES: dict[str, NamedNode] = {
    "ontology": ONTOLOGY,
    "shapes": SHAPES,
    "semantic-map": SEMANTIC_MAP,
    "placement": PLACEMENT,
    "commonsense": COMMONSENSE,
    "free-space": FREE_SPACE,
    "capability": CAPABILITY,
}

_SAFE = re.compile(r"[^A-Za-z0-9._-]+")


def episodic(log_id: str) -> NamedNode:
    """The graph that holds one ingested log's episodic memory."""
    return NamedNode(EPISODIC_PREFIX + _SAFE.sub("_", log_id))


def for_file(path: str) -> NamedNode:
    """The graph that ``tidykb load PATH`` uses when no graph is named: the file's name, less extension."""
    name = re.sub(r"\.(gz|bz2|xz)$", "", path.replace("\\", "/").rsplit("/", 1)[-1])
    stem = name.rsplit(".", 1)[0] if "." in name.lstrip(".") else name
    return NamedNode(FILE_PREFIX + (_SAFE.sub("_", stem) or "unnamed"))


def is_episodic(graph: NamedNode) -> bool:
    return graph.value.startswith(EPISODIC_PREFIX)


def resolve(name: str) -> NamedNode:
    """A graph from a short alias (``ontology``), ``episodic/<log>`` or a full IRI."""
    if name in ALIASES:
        return ALIASES[name]
    if name.startswith("episodic/"):
        return episodic(name.removeprefix("episodic/"))
    if name.startswith("file/"):
        return NamedNode(FILE_PREFIX + _SAFE.sub("_", name.removeprefix("file/")))
    from kb.errors import UsageError

    if ":" in name:
        try:
            return NamedNode(name.removeprefix("<").removesuffix(">"))
        except ValueError as err:
            raise UsageError(f"graph {name!r} is not a valid IRI: {err}") from None
    raise UsageError(f"unknown graph {name!r}; use one of {', '.join(ALIASES)}, episodic/<log>, file/<name> "
                     "or a full IRI")


def short_name(graph: NamedNode) -> str:
    for alias, node in ALIASES.items():
        if node == graph:
            return alias
    if is_episodic(graph):
        return "episodic/" + graph.value.removeprefix(EPISODIC_PREFIX)
    if graph.value.startswith(FILE_PREFIX):
        return "file/" + graph.value.removeprefix(FILE_PREFIX)
    return graph.value
