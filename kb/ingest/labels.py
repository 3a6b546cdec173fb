"""Detector labels -> ontology classes, read from the ontology graph (``tidy:cocoLabel``).

A label with no class is counted and reported by ingest, never turned into a new class: a typo in a
detector's label set must not grow the ontology.
"""
from __future__ import annotations

import re
from collections.abc import Mapping

from kb import queries
from kb.errors import UsageError
from kb.store import Store


def normalize(label: str) -> str:
    """Labels compare without case and with ``_``/``-`` as spaces (``wine_glass`` is ``wine glass``)."""
    return re.sub(r"[\s_-]+", " ", label.strip().lower())


class LabelMap:
    """Detector label -> class IRI (a string)."""

    def __init__(self, classes: Mapping[str, str]) -> None:
        self._classes = {normalize(k): v for k, v in classes.items()}

    @classmethod
    def from_store(cls, store: Store) -> "LabelMap":
        rows = queries.select(store, "detector_labels")
        mapping: dict[str, str] = {}
        for row in rows:
            label, iri = str(row["label"].value), str(row["cls"].value)  # type: ignore[union-attr]
            key = normalize(label)
            if key in mapping and mapping[key] != iri:
                raise UsageError(f"the ontology gives detector label {label!r} two classes: "
                                 f"{mapping[key]} and {iri}")
            mapping[key] = iri
        if not mapping:
            raise UsageError("the store has no ontology with detector labels (tidy:cocoLabel); "
                             "load ontologies/tidy.ttl into the ontology graph first")
        return cls(mapping)

    def get(self, label: str) -> str | None:
        return self._classes.get(normalize(label))

    def __len__(self) -> int:
        return len(self._classes)
