"""The ``flowdivider`` command line.  It only parses, calls library functions and prints.

Exit status: 0 success; 1 a physical/numerical failure (:class:`SolverError`);
2 bad input (unknown option, out-of-range value, malformed file), always with one
line on stderr that starts with ``error:``; 130 interrupted.

Each subcommand lives in ``flowdivider/cli/<name>.py`` and exposes
``register(subparsers, parents)``; it sets ``func`` on its parser to a function
``run(args) -> (result_dict, human_text)``.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from collections.abc import Sequence

from flowdivider.errors import ParameterError, SolverError

#: a negative number, optionally with a unit (see :class:`_Parser`)
_NEGATIVE_QUANTITY = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*[A-Za-z%/^*.0-9 ]*$")

COMMANDS = (
    "ratio",
    "size",
    "simulate",
    "metrics",
    "stability",
    "steady",
    "design",
    "sensitivity",
    "optimize",
    "compare",
    "tolerance",
    "reproduce",
)


class _Parser(argparse.ArgumentParser):
    """argparse with the project's error convention: one ``error:`` line, exit 2.

    A negative number with a unit (``--temperature -20degC``, ``--qs -1L/min``) is a
    value, not an option: argparse's own test knows only bare numbers, so the value
    reached no parser and the user read "expected one argument" instead of the range.
    """

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_QUANTITY

    def error(self, message: str) -> None:  # type: ignore[override]
        raise ParameterError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    from flowdivider import __version__

    common = _Parser(add_help=False)
    common.add_argument("--json", action="store_true",
                        help="print exactly one JSON object on stdout (SI units)")
    parser = _Parser(prog="flowdivider",
                     description="Design, simulate and optimise hydraulic flow divider valves.")
    parser.add_argument("--version", action="version", version=f"flowdivider {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"flowdivider.cli.{name}")
        except ModuleNotFoundError as e:  # a command not built yet
            if e.name and e.name.endswith(f"cli.{name}"):
                continue
            raise
        mod.register(sub, [common])
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    from flowdivider.cli._common import check_paths, emit, print_error

    args = None
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help(sys.stderr)
            print("error: a COMMAND is required (one of: " + ", ".join(COMMANDS) + ")",
                  file=sys.stderr)
            return 2
        check_paths(args)  # every --out, --plot, --design: refused before any work
        result, text = args.func(args)
        emit(args, result, text)
        status = int(getattr(args, "exit_status", 0))
        if status:  # a completed run that found a physical failure (e.g. instability)
            print(f"error: {getattr(args, 'exit_message', 'physical failure')}",
                  file=sys.stderr)
        return status
    except ParameterError as e:
        print_error(e)
        return 2
    except SolverError as e:
        print_error(e)
        return 1
    except KeyboardInterrupt:  # one line; a command may say how to continue (--resume)
        hint = getattr(args, "on_interrupt", None)
        raw = list(argv) if argv is not None else sys.argv[1:]
        print(f"error: {hint(raw, args) if hint else 'interrupted'}", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
