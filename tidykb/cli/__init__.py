"""The ``tidykb`` command line: one module per verb, each a thin layer over the Python API.

Every module in this package that defines ``register(subparsers)`` adds its verb (or verb group).
The parser only defines arguments; ``set_defaults(func=...)`` dispatches. Results go to stdout,
diagnostics to stderr. Exit codes: 0 ok, 1 failure, 2 usage error, 3 finished but data lost or skipped.
"""
from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from collections.abc import Sequence

from kb.errors import EXIT_FAILURE, EXIT_OK, EXIT_USAGE, TidyKBError
from kb.store import cut


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, as for every other usage error
        self.print_usage(sys.stderr)
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="tidykb", description="Knowledge-graph memory and tidy-up planning for a home robot.",
                     epilog="Exit codes: 0 ok, 1 failure, 2 usage error, 3 done with data lost or skipped.")
    parser.add_argument("--store", metavar="LOCATION", default=None,
                        help="a path (embedded Oxigraph), 'memory:' or an http(s):// SPARQL endpoint "
                             "(default: $TIDYKB_STORE or ~/.local/share/tidykb/store)")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bars or notes on stderr")
    subparsers = parser.add_subparsers(dest="verb", metavar="VERB", parser_class=_Parser)
    for module in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if module.name.startswith("_"):
            continue
        verb = importlib.import_module(f"{__name__}.{module.name}")
        if hasattr(verb, "register"):
            verb.register(subparsers)
    return parser


def error_line(message: str, limit: int = 1000) -> str:
    """``tidykb: error: MESSAGE``, cut to at most ``limit`` characters (a parser may echo a whole input)."""
    head = "tidykb: error: "
    room = limit - len(head)
    if len(message) > room:
        message = cut(message, room - len(f"... ({len(message):,} more characters)"))
    return head + message


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        code = args.func(args)
    except TidyKBError as err:
        # One line of a sane length, whatever the message quotes (a parser may echo a whole input).
        lines = str(err).splitlines() or [type(err).__name__]
        print(error_line(lines[0]), file=sys.stderr)
        return err.exit_code
    except KeyboardInterrupt:
        print("tidykb: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # stdout closed early (`tidykb export | head`): not an error of ours.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except OSError as err:  # after BrokenPipeError, one of them
        # A path the file system refuses (a name too long, no permission, a full disk): nothing was written
        # (every store write is one atomic step), so a failure like any other, in one line.
        where = f": {err.filename}" if err.filename is not None else ""
        print(error_line(f"{err.strerror or type(err).__name__}{where}"), file=sys.stderr)
        return EXIT_FAILURE
    return EXIT_OK if code is None else int(code)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
