"""Files the package writes: JSON-ready values, atomic JSON files, figures.

One place for each rule, so that every command, the report and the optimiser write the
same way:

* :func:`jsonable` turns numpy scalars and arrays, tuples, sets and dataclasses into
  JSON values; a non-finite float becomes ``null`` (JSON has no NaN, and a silent NaN
  must never look like a number).
* :func:`write_json` writes a file atomically (temporary file in the same directory,
  fsync, rename), so a reader or an interrupted run never sees half a file.
* :func:`save_figure` saves a matplotlib figure as PNG or SVG by the suffix, at one
  resolution, creating the directory; any other suffix is a :class:`ParameterError`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from flowdivider.errors import ParameterError

#: resolution of every PNG the package writes [dots per inch]
FIGURE_DPI = 130
#: figure formats by file suffix
FIGURE_FORMATS = {".png": "png", ".svg": "svg"}


def jsonable(obj: Any) -> Any:
    """``obj`` with numpy values, tuples, sets and dataclasses made JSON-ready.

    Non-finite floats become ``None`` (``null``); dictionary keys become strings.
    """
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {k: jsonable(v) for k, v in dataclasses.asdict(obj).items()}
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def dumps(obj: Any, indent: int | None = None, sort_keys: bool = False) -> str:
    """JSON text of :func:`jsonable` ``(obj)`` (never ``NaN`` or ``Infinity``)."""
    return json.dumps(jsonable(obj), indent=indent, sort_keys=sort_keys, allow_nan=False)


def write_json(path: str | os.PathLike[str], obj: Any, *, indent: int = 2,
               sort_keys: bool = True) -> Path:
    """Write :func:`jsonable` ``(obj)`` to ``path`` atomically (temp file, fsync, rename)."""
    path = Path(path)
    text = dumps(obj, indent=indent, sort_keys=sort_keys) + "\n"
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def save_figure(fig: Any, path: str | os.PathLike[str], *, dpi: int = FIGURE_DPI) -> Path:
    """Save a matplotlib figure as PNG or SVG by the suffix of ``path``.

    The directory is created if needed. Raises :class:`ParameterError` for another
    suffix, naming the path.
    """
    p = Path(path)
    fmt = FIGURE_FORMATS.get(p.suffix.lower())
    if fmt is None:
        raise ParameterError(f"figure file {str(p)!r} must end in .png or .svg")
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, format=fmt, dpi=dpi)
    return p
