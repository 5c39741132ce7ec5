"""Helpers shared by the subcommands: argument types, design loading, path checks, output.

``jsonable`` and ``write_json`` are :mod:`flowdivider.files`'s (re-exported for the
subcommands); ``table`` is :func:`flowdivider.text.table`.

:func:`check_paths` is called by :func:`flowdivider.cli.main.main` for every command
right after parsing, before any work: each path option named in :data:`PATH_OPTIONS`
(``--out`` a directory, ``--plot`` a figure file, ``--design`` an input file) is checked
with :mod:`flowdivider.files`'s checks; a command whose option means something else
declares it with ``parser.set_defaults(path_kinds={"out": "file", "files": "input"})``.
"""


from __future__ import annotations

import argparse
import math
import sys

from flowdivider.errors import ParameterError
from flowdivider.files import (
    FIGURE_FORMATS,
    check_input_file,
    check_output_dir,
    check_output_file,
    dumps,
    jsonable,
    write_json,
)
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


def seed(text: str) -> int:
    """argparse ``type=``: a random seed, a whole number >= 0."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a whole number >= 0")
    return v


def positive_float(text: str) -> float:
    v = finite_float(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return v


def quantity(dimension: str, *, positive: bool = False):
    """argparse ``type=`` factory: a finite number with an optional unit of ``dimension``
    (a key of :data:`flowdivider.units.DIMENSIONS`), returned in SI (temperatures in
    degC); a bare number is SI (degC).  ``positive=True`` also requires > 0.

    Example: ``p.add_argument("--qs", type=quantity("flow", positive=True))`` takes
    ``1e-3``, ``60L/min`` or ``"1e-3 m^3/s"``; ``--qs 13mm`` is refused naming the
    expected dimension (argparse names the option).
    """
    from flowdivider.units import parse_quantity

    def parse(text: str) -> float:
        try:
            v = parse_quantity(text, dimension, "value")
        except ParameterError as e:
            raise argparse.ArgumentTypeError(str(e).removeprefix("value = ")) from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{text!r} must be a finite number")
        if positive and v <= 0:
            raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
        return v

    parse.__name__ = dimension  # argparse's fallback message names the type
    return parse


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


def fraction(name: str | None = None, *, low_open: bool = True, high_open: bool = True):
    """argparse ``type=`` factory: a fraction in ``[0, 1]`` (each end open or closed), as
    a bare number (``0.5``) or a percentage (``50%``, ``50 percent``; pint's
    dimensionless units), returned as the fraction.  ``name`` (the library's name of
    the quantity, e.g. ``"phi_frac"``) is added to the range message.

    Example: ``--phi-frac`` takes ``0.35`` or ``35%``; ``--phi-frac 13mm`` is refused
    naming the expected dimension, ``--phi-frac 150%`` naming the accepted range.
    """
    dimensionless = quantity("dimensionless")
    rng = f"{'(' if low_open else '['}0, 1{')' if high_open else ']'}"
    what = f"{name} = " if name else ""

    def parse(text: str) -> float:
        v = dimensionless(text)
        if (v <= 0.0 if low_open else v < 0.0) or (v >= 1.0 if high_open else v > 1.0):
            raise argparse.ArgumentTypeError(
                f"{what}{text!r} is outside the accepted range {rng} (a fraction, or a "
                f"percentage such as 50%)")
        return v

    parse.__name__ = "fraction"
    return parse


def add_design_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--design", metavar="FILE", help="design TOML file (default: paper Table 3)")
    p.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                   help="override a design parameter: SI, or with a unit of its "
                        "dimension (r=13.3mm, dPt=79bar); repeatable")


def _sets_anything(path) -> bool:
    """Whether a (valid) design TOML file assigns any value, top level or ``[design]``."""
    import tomllib
    from pathlib import Path

    data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    return bool(data.get("design", data))


def load_design(args: argparse.Namespace):
    from flowdivider.design import ValveDesign

    path = getattr(args, "design", None)
    if path:
        check_input_file(path, "--design")  # a regular file within the size cap
    d = ValveDesign.from_toml(path) if path else ValveDesign()
    if path and d == ValveDesign() and not _sets_anything(path):
        print(f"note: --design {path} sets no parameter; the paper's Table 3 design is "
              "used", file=sys.stderr)
    return d.with_overrides(getattr(args, "set", []))


#: argparse destination -> kind of path, checked by :func:`check_paths` for every command:
#: ``"dir"`` an output directory, ``"figure"`` an output .png/.svg file, ``"file"`` any
#: output file, ``"input"`` an input file (regular, within the size cap), None unchecked
PATH_OPTIONS: dict[str, str | None] = {"out": "dir", "plot": "figure", "design": "input"}


def check_path(value, kind: str, what: str):
    """Check one path of ``kind`` (see :data:`PATH_OPTIONS`); ParameterError naming it."""
    if kind == "dir":
        return check_output_dir(value, what)
    if kind == "figure":
        return check_output_file(value, what, suffixes=tuple(FIGURE_FORMATS))
    if kind == "file":
        return check_output_file(value, what)
    if kind == "input":
        return check_input_file(value, what)
    raise ValueError(f"unknown path kind {kind!r}")


def check_paths(args: argparse.Namespace) -> None:
    """Refuse, before any work, every path option of ``args`` that cannot be used.

    Output directories and files that are an existing file where a directory is meant,
    a device (``/dev/null``), a FIFO, under a file or not writable, and input files
    that are not regular files or exceed the size cap
    (:func:`flowdivider.files.max_input_bytes`): exit status 2 with one line naming the
    option and the path.  ``args.path_kinds`` (set by a parser) overrides
    :data:`PATH_OPTIONS`.
    """
    kinds = {**PATH_OPTIONS, **(getattr(args, "path_kinds", None) or {})}
    for dest, kind in kinds.items():
        value = getattr(args, dest, None)
        if value is None or kind is None:
            continue
        what = (f"--{dest.replace('_', '-')}" if dest in PATH_OPTIONS else
                "input file" if kind == "input" else "output path")
        for v in value if isinstance(value, (list, tuple)) else [value]:
            check_path(v, kind, what)


def emit(args: argparse.Namespace, result: dict, text: str | None) -> None:
    if getattr(args, "json", False):
        sys.stdout.write(dumps(result) + "\n")
    elif text:
        sys.stdout.write(text.rstrip("\n") + "\n")


__all__ = [
    "ParameterError",
    "PATH_OPTIONS",
    "add_design_args",
    "check_input_file",
    "check_output_dir",
    "check_output_file",
    "check_path",
    "check_paths",
    "emit",
    "finite_float",
    "fraction",
    "fraction_closed",
    "jsonable",
    "load_design",
    "positive_float",
    "positive_int",
    "print_error",
    "quantity",
    "table",
    "write_json",
]
