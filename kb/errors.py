"""Errors with a documented exit code, so the CLI can turn any of them into one line on stderr."""
from __future__ import annotations

# Exit codes are a contract with users and scripts (see README, "Exit codes").
EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2
EXIT_DATA_LOST = 3


class TidyKBError(Exception):
    """Base class: a failure the user can act on. ``str(err)`` is a one-line message."""

    exit_code = EXIT_FAILURE


class InputError(TidyKBError):
    """Bad input data (malformed RDF, a damaged log, an invalid edit). Nothing was written."""

    def __init__(self, message: str, *, source: str | None = None, line: int | None = None,
                 column: int | None = None) -> None:
        where = source or ""
        if line is not None:
            where += f":{line}" + (f":{column}" if column is not None else "")
        super().__init__(f"{where}: {message}" if where else message)
        self.source, self.line, self.column = source, line, column


class UsageError(TidyKBError):
    """The request itself is wrong: an unknown query, parameter, graph or option."""

    exit_code = EXIT_USAGE


class StoreError(TidyKBError):
    """The store could not be opened or reached, or refused an operation."""


class ValidationError(InputError):
    """Data violates the SHACL shapes or makes the ontology inconsistent. Nothing was written."""

    def __init__(self, message: str, violations: list[str] | None = None, **kw) -> None:
        super().__init__(message, **kw)
        self.violations = violations or []
