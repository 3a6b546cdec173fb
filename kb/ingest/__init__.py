"""Robot logs (ROS 2 MCAP) -> episodic memory: one named graph of detection and action events per log."""
from __future__ import annotations

from kb.ingest.ingest import (IngestOptions, IngestReport, LogGraph, build_log_graph, forget, ingest,
                              ingest_action_log, ingest_many, log_graph, log_identity)
from kb.ingest.labels import LabelMap
from kb.ingest.reader import LogError, LogReader

__all__ = ["IngestOptions", "IngestReport", "LogGraph", "LabelMap", "LogError", "LogReader", "build_log_graph",
           "forget", "ingest", "ingest_action_log", "ingest_many", "log_graph", "log_identity"]
