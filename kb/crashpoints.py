"""Numbered write boundaries, so a test can kill the process at each one in turn (``TIDYKB_CRASH_AT``).

Every place where the store is about to change, or has just changed, calls :func:`boundary`. With
``TIDYKB_CRASH_AT=N`` in the environment the process ends with ``os._exit(CRASH_EXIT)`` at the Nth call,
which, like ``kill -9``, runs no ``finally`` blocks, flushes nothing and releases no locks by hand; the
store must then open in the state from before or after the interrupted operation. The crash-point tests
(tests/kb/test_crash_points.py, benchmarks/reliability.py) run a command with N = 1, 2, ... until it
finishes without reaching N, so every boundary is tried, in order, rather than at random delays.

``TIDYKB_CRASH_TRACE=PATH`` appends each boundary's number and name to PATH (what a failing crash test
reports as the place it crashed). Without either variable a boundary costs one dictionary lookup.
"""
from __future__ import annotations

import os
import threading

ENV = "TIDYKB_CRASH_AT"
TRACE_ENV = "TIDYKB_CRASH_TRACE"
#: The exit status of a simulated crash (none of tidykb's documented exit codes).
CRASH_EXIT = 86

_lock = threading.Lock()
_count = 0


def boundary(name: str) -> None:
    """A write boundary named ``name`` (e.g. ``before update``); the process ends here if it is the Nth."""
    at, trace = os.environ.get(ENV), os.environ.get(TRACE_ENV)
    if not at and not trace:
        return
    global _count
    with _lock:
        _count += 1
        n = _count
        if trace:
            with open(trace, "a", encoding="utf-8") as fh:
                fh.write(f"{n}\t{name}\n")
        if at and n == int(at):
            os._exit(CRASH_EXIT)


def reset() -> None:
    """Start counting from 1 again (a forked child that runs a second command)."""
    global _count
    with _lock:
        _count = 0


# The children are forked from a fork server that has imported tidykb but never opened a store: a child
# forked from a process that has (pytest, a soak) would inherit pyoxigraph's thread pool without its
# threads, and hang in its first bulk load.
_PRELOAD = ["tidykb.cli", "kb.ingest", "kb.validation", "reasoner.semantic.map", "reasoner.placement.facts"]
_context = None


def _child(argv: list[str], crash_at: int | None, trace: str | None) -> None:  # pragma: no cover - child
    code = 99
    try:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)
        os.dup2(null, 2)
        os.environ.pop(ENV, None)
        os.environ.pop(TRACE_ENV, None)
        if crash_at is not None:
            os.environ[ENV] = str(crash_at)
        if trace is not None:
            os.environ[TRACE_ENV] = trace
        reset()
        from tidykb.cli import main

        try:
            code = main(argv)
        except SystemExit as exit_:
            code = int(exit_.code or 0)
    finally:
        os._exit(code)


def run_forked(argv: list[str], crash_at: int | None, *, trace: str | None = None) -> int:
    """Run ``tidykb ARGV`` in a child process (forked from a fork server with tidykb imported: a fraction of
    a second, not a new interpreter's imports) that crashes at boundary ``crash_at`` (None: never); its
    exit status, ``CRASH_EXIT`` if it crashed. The caller must not hold the store open. The child's
    stdout and stderr go to /dev/null."""
    global _context
    if _context is None:
        import multiprocessing

        _context = multiprocessing.get_context("forkserver")
        _context.set_forkserver_preload(_PRELOAD)
    process = _context.Process(target=_child, args=(list(argv), crash_at, trace))
    process.start()
    process.join()
    return int(process.exitcode)


def boundaries(argv: list[str], trace: str) -> list[str]:
    """The write boundaries that ``tidykb ARGV`` passes, in order (it runs to the end once)."""
    if os.path.exists(trace):
        os.unlink(trace)
    run_forked(argv, None, trace=trace)
    if not os.path.exists(trace):
        return []
    with open(trace, encoding="utf-8") as fh:
        return [line.rstrip("\n").split("\t", 1)[1] for line in fh if "\t" in line]
