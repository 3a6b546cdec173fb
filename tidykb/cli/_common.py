"""Helpers shared by the verbs: opening the store, reading inputs and writing outputs (files or ``-``)."""
from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

from kb.errors import UsageError
from kb.store import Store, open_store


@contextlib.contextmanager
def store_from(args: argparse.Namespace, *, read_only: bool = False) -> Iterator[Store]:
    """The store of ``--store``; ``read_only`` for verbs that only read (they share a store on disk with
    each other). Notes what opening it cleaned up after an interrupted write. When the block raises (a
    refused command), the packaged ontology and shapes that ``bootstrap.ensure_ontology`` put in during it
    are taken out again (`bootstrap.undo`)."""
    from kb import bootstrap

    store = open_store(args.store, read_only=read_only)
    for line in getattr(store, "recovered", ()):
        note(args, f"tidykb: {line} (left by an interrupted write)")
    try:
        yield store
    except BaseException:
        # Refused: the packaged ontology the verb put in first goes too (the store exactly as it was).
        bootstrap.undo(store)
        raise
    else:
        bootstrap.forget_undo(store)
    finally:
        store.close()


def read_input(path: str) -> bytes:
    if path == "-":
        return sys.stdin.buffer.read()
    p = Path(path)
    if not p.is_file():
        raise UsageError(f"{path}: no such file")
    return p.read_bytes()


@contextlib.contextmanager
def open_output(path: str | None) -> Iterator[BinaryIO]:
    """A binary stream for ``path``; ``-`` or None is stdout. A file is written only on success."""
    if path in (None, "-"):
        yield sys.stdout.buffer
        sys.stdout.buffer.flush()
        return
    target = Path(path)
    if not target.parent.exists():
        raise UsageError(f"{path}: directory {target.parent} does not exist")
    tmp = target.with_name(f".{target.name}.partial")
    with open(tmp, "wb") as fh:
        try:
            yield fh
        except BaseException:
            fh.close()
            tmp.unlink(missing_ok=True)
            raise
    tmp.replace(target)


def note(args: argparse.Namespace, message: str) -> None:
    """A diagnostic for people, on stderr; silenced by --quiet."""
    if not getattr(args, "quiet", False):
        print(message, file=sys.stderr)
