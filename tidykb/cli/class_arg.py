"""A verb's CLASS argument: free text read by reasoner.class_names, with a note on stderr of what it was taken for."""
from __future__ import annotations

import argparse

from kb.store import Store
from reasoner.class_names import resolve_class_name
from tidykb.cli._common import note


def class_arg(args: argparse.Namespace, text: str, store: Store | None = None) -> str:
    """The class IRI for ``text`` ("mug" -> tidy:Cup); says why on stderr unless the text names the class itself.

    Refuses (UsageError, exit 2) with the nearest names when nothing is close. ``store``: read the classes from
    its ontology graph (a class added by ``tidykb onto add-class`` counts), else from the packaged ontology.
    """
    taken = resolve_class_name(text, store)
    if not taken.exact:
        note(args, taken.note())
    return taken.iri
