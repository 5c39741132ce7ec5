"""Helpers shared by the subcommands: argument types, design loading, output."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np

from flowdivider.errors import ParameterError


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


def jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, tuples and dataclasses to JSON-ready values."""
    import dataclasses

    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {k: jsonable(v) for k, v in dataclasses.asdict(obj).items()}
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    return obj


def emit(args: argparse.Namespace, result: dict, text: str | None) -> None:
    if getattr(args, "json", False):
        sys.stdout.write(json.dumps(jsonable(result), allow_nan=False) + "\n")
    elif text:
        sys.stdout.write(text.rstrip("\n") + "\n")


def table(rows: list[tuple[str, ...]], header: tuple[str, ...] | None = None) -> str:
    """A plain aligned text table."""
    all_rows = ([header] if header else []) + rows
    widths = [max(len(str(r[i])) for r in all_rows) for i in range(len(all_rows[0]))]
    lines = []
    for j, r in enumerate(all_rows):
        lines.append("  ".join(str(c).ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
        if header and j == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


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
]
