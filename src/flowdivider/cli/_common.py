"""Helpers shared by the subcommands: argument types, design loading, output.

``jsonable`` and ``write_json`` are :mod:`flowdivider.files`'s (re-exported for the
subcommands); ``table`` is :func:`flowdivider.text.table`.
"""

from __future__ import annotations

import argparse
import math
import sys

from flowdivider.errors import ParameterError
from flowdivider.files import dumps, jsonable, write_json
from flowdivider.text import table


def print_error(e: BaseException) -> None:
    msg = str(e).strip().replace("\n", " ") or e.__class__.__name__
    print(f"error: {msg}", file=sys.stderr)


def finite_float(text: str) -> float:
    """argparse ``type=``: a finite float."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number")
    return v


def positive_float(text: str) -> float:
    v = finite_float(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return v


def positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a whole number >= 1")
    return v


def fraction_closed(text: str) -> float:
    """A finite float in [0, 1]."""
    v = finite_float(text)
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"{text!r} is outside the accepted range [0, 1]")
    return v


def add_design_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--design", metavar="FILE", help="design TOML file (default: paper Table 3)")
    p.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                   help="override a design parameter (SI units); repeatable")


def load_design(args: argparse.Namespace):
    from flowdivider.design import ValveDesign

    d = ValveDesign.from_toml(args.design) if getattr(args, "design", None) else ValveDesign()
    return d.with_overrides(getattr(args, "set", []))


def emit(args: argparse.Namespace, result: dict, text: str | None) -> None:
    if getattr(args, "json", False):
        sys.stdout.write(dumps(result) + "\n")
    elif text:
        sys.stdout.write(text.rstrip("\n") + "\n")


__all__ = [
    "ParameterError",
    "add_design_args",
    "emit",
    "finite_float",
    "fraction_closed",
    "jsonable",
    "load_design",
    "positive_float",
    "positive_int",
    "print_error",
    "table",
    "write_json",
]
