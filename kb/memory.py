"""Memory questions on a memory of any size: each shipped query, run over only the logs that can answer it.

Each memory question is a shipped query (``queries/*.rq``) that is right on any store by itself, but it
reads the detections of every log: on a memory of thousands of logs (benchmarks/scale.py: 4,100 logs,
1.4 M detections) that takes seconds. The summary that ingest writes on each log (kb/ingest/events.py:
the days it has detections on, the start of its last episode) says which logs can hold the answer:

* a question with a time window (``start``/``end``) or a weekday: the logs with detections on a day of the
  window (or on that weekday);
* the latest detection (``last_seen``) or episode (``latest_patrol_detections``): the newest logs first,
  more of them until the answer is later than everything in the logs left out.

The index is one triple per log and day (``tidy:detectionDay``) or per log (``tidy:lastEpisodeStartTime``),
so finding the logs reads one index range, not every summary. ``ask`` runs the same query text
restricted to those graphs and every graph without the index (ontology, maps, hand-loaded graphs, older
ingests: ``unindexed_graphs.rq``): a SPARQL dataset clause (``FROM NAMED``,
:func:`kb.queries.with_named_graphs`), so every backend honours it. The rows are those of the query on the
whole store (tests/queries/test_memory_pruning.py compares both on every question).
"""
from __future__ import annotations

from collections.abc import Callable
from datetime import datetime, timedelta, timezone
from typing import Any

from pyoxigraph import Literal, NamedNode

from kb import queries
from kb.store import SelectResult, Store

# Questions with a time window (start/end parameters) or a weekday.
WINDOWED = ("detections_between", "detections_by_hour", "detections_by_weekday", "detections_in_box",
            "robot_pose_at_detections", "counts_per_class_per_day")
# The newest logs read first by a latest-question; 4x more at each retry.
FIRST_LOGS = 8
# Above this many graphs a dataset clause costs more than it saves (and makes a long request to a server).
MAX_NAMED = 2000


def ask(store: Store, name: str, **params: Any) -> SelectResult:
    """The rows of the shipped query ``name`` with ``params``, reading only the logs that can hold them."""
    query = queries.load_query(name)
    text = query.bind(**params)  # parameter errors first, as for any query
    given = {k: v for k, v in params.items() if v is not None}
    found: SelectResult | None = None
    if name in WINDOWED:
        graphs = _window_graphs(store, query, given)
        found = None if graphs is None else _select(store, queries.with_named_graphs(text, graphs))
    elif name in ("last_seen", "last_seen_object"):
        found = _newest_first(store, "logs_by_detection_day", "day",
                              lambda graphs: _select(store, queries.with_named_graphs(text, graphs)),
                              _later_than_day)
    elif name == "latest_patrol_detections" and "episode" not in given:
        found = _latest_patrol(store, query)
    return _select(store, text) if found is None else found


def _select(store: Store, text: str) -> SelectResult:
    result = store.query(text)
    assert isinstance(result, SelectResult)
    return result


def _unindexed(store: Store) -> list[NamedNode] | None:
    """The graphs to read with every question; None where the store lists none, not even the ontology: a
    store that lists no graph with ``GRAPH ?g {}``, or one without an ontology. The
    question then reads every graph."""
    found = [r["graph"] for r in queries.select(store, "unindexed_graphs") if r["graph"] is not None]
    return found or None


# -- time windows -----------------------------------------------------------------------------------------

def _window_graphs(store: Store, query: queries.NamedQuery, params: dict) -> list[NamedNode] | None:
    """The graphs that can hold a row of ``query``: None when the question has no window to prune by."""
    p = query.parameters
    start = p["start"].to_term(params["start"], query.name) if "start" in params else None
    end = p["end"].to_term(params["end"], query.name) if "end" in params else None
    weekday = int(params["weekday"]) if "weekday" in params else None
    if start is None and end is None and weekday is None:
        return None
    always = _unindexed(store)
    if always is None:
        return None
    rows = queries.select(store, "logs_in_window", start=start, end=end)
    logs = {r["graph"] for r in rows if weekday is None or _time(r["day"]).isoweekday() == weekday}
    graphs = sorted(logs, key=lambda g: g.value) + always
    return graphs if len(graphs) <= MAX_NAMED else None


def _time(term: Any) -> datetime:
    stamp = datetime.fromisoformat(str(term.value if isinstance(term, Literal) else term).replace("Z", "+00:00"))
    return stamp if stamp.tzinfo else stamp.replace(tzinfo=timezone.utc)


# -- the latest detection or episode ----------------------------------------------------------------------

def _newest_first(store: Store, index: str, key: str, run: Callable[[list[NamedNode]], SelectResult],
                  settles: Callable[[SelectResult, Any], bool]) -> SelectResult | None:
    """``run`` over the newest logs by the index query ``index`` (newest first; ``key`` its value column),
    more of them until the answer ``settles`` it: later than the value of every log left out. None when
    that needs (nearly) every log: the plain query is then as fast."""
    always = _unindexed(store)
    if always is None:
        return None
    index_text = queries.load_query(index).bind()
    n = FIRST_LOGS
    while n + len(always) <= MAX_NAMED:
        # n + 1 rows: the first n hold the newest logs (a log may fill several rows, one per day), and no
        # log left out has a value after that of row n + 1.
        rows = _select(store, f"{index_text}\nLIMIT {n + 1}").rows
        chunk = list(dict.fromkeys(r["graph"] for r in rows[:n]))
        result = run(chunk + always)
        if len(rows) <= n or settles(result, rows[n][key]):
            return result
        n *= 4
    return None


def _later_than_day(result: SelectResult, day: Literal) -> bool:
    """Whether the latest detection found is after the UTC day that starts at ``day``."""
    if not result.rows:
        return False
    after = _time(day) + timedelta(days=1)
    return _time(result.rows[0]["time"]) >= after


def _latest_patrol(store: Store, query: queries.NamedQuery) -> SelectResult | None:
    """The latest patrol's detections: the latest episode found in the newest logs (by the start of their last
    episode), then its detections. None (read every log) when the newest logs hold no patrol with a start."""
    episode_text = queries.load_query("latest_episode").bind()
    read: list[list[NamedNode]] = []

    def latest_episode(graphs: list[NamedNode]) -> SelectResult:
        read.append(graphs)
        return _select(store, queries.with_named_graphs(episode_text, graphs))

    def settles(rows: SelectResult, bound: Literal) -> bool:
        # Any patrol outranks every other episode: a chunk whose latest is not a patrol proves nothing.
        first = rows.rows[0] if rows.rows else None
        return first is not None and first["start"] is not None and int(first["patrol"].value) == 1 \
            and _time(first["start"]) > _time(bound)

    found = _newest_first(store, "logs_by_episode_start", "time", latest_episode, settles)
    if found is None or not found.rows:
        return None
    return _select(store, queries.with_named_graphs(query.bind(episode=found.rows[0]["episode"]), read[-1]))
