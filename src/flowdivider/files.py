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
* :func:`check_output_dir` / :func:`check_output_file` refuse, before any work, an output
  path that is an existing non-directory (a file, a device such as ``/dev/null``, a FIFO),
  that sits under a file, or whose directory is not writable; :func:`check_input_file`
  and :func:`read_text` accept only a regular file (a FIFO or ``/dev/zero`` is refused,
  never opened for reading), at most :func:`max_input_bytes` long (default
  :data:`DEFAULT_MAX_INPUT_BYTES`, overridden by the environment variable
  :data:`MAX_INPUT_ENV`), decoded as UTF-8 with an error naming the file and the byte.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import stat
from pathlib import Path
from typing import Any

import numpy as np

from flowdivider.errors import ParameterError

#: resolution of every PNG the package writes [dots per inch]
FIGURE_DPI = 130
#: figure formats by file suffix
FIGURE_FORMATS = {".png": "png", ".svg": "svg"}
#: largest input file (design TOML, recorded CSV) read by default [bytes]: 64 MiB
DEFAULT_MAX_INPUT_BYTES = 64 * 1024 * 1024
#: environment variable that overrides :data:`DEFAULT_MAX_INPUT_BYTES` (a whole number of
#: bytes, optionally with a suffix k, M or G: ``FLOWDIVIDER_MAX_INPUT_BYTES=512M``)
MAX_INPUT_ENV = "FLOWDIVIDER_MAX_INPUT_BYTES"
_SIZE_SUFFIX = {"": 1, "K": 1024, "M": 1024**2, "G": 1024**3}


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
    return write_text(path, dumps(obj, indent=indent, sort_keys=sort_keys) + "\n")


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``path`` atomically: a temporary file in the same directory,
    fsync, rename, so a reader or an interrupted run never sees half a file."""
    path = Path(path)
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


# ------------------------------------------------------------------ paths, checked early
def _kind(mode: int) -> str:
    """What a non-regular, non-directory file is, in words."""
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _nearest_existing(p: Path) -> tuple[Path, os.stat_result]:
    """The deepest existing ancestor of ``p`` (``p`` itself if it exists) and its stat."""
    q = p
    while True:
        try:
            return q, q.stat()
        except FileNotFoundError:
            if q.parent == q:
                raise
            q = q.parent
        except NotADirectoryError:  # a component of q is a file: go up to find it
            q = q.parent


def _check_creatable_dir(p: Path, what: str, start: Path | None = None) -> None:
    """``p`` (absent) can be created: the nearest existing ancestor of ``start`` (default
    ``p``) is a writable directory; the message names ``p``."""
    anc, st = _nearest_existing((start or p).absolute())
    if not stat.S_ISDIR(st.st_mode):
        raise ParameterError(f"{what} {str(p)!r} cannot be created: {str(anc)!r} is "
                             f"{'a file' if stat.S_ISREG(st.st_mode) else _kind(st.st_mode)}"
                             ", not a directory; give a directory path")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise ParameterError(f"{what} {str(p)!r} cannot be created: the directory "
                             f"{str(anc)!r} is not writable; give a writable directory")


def check_output_dir(path: str | os.PathLike[str], what: str = "--out") -> Path:
    """Refuse an output directory that cannot be written, before any work is done.

    Accepted: an existing writable directory, or a path whose nearest existing ancestor
    is a writable directory (it is created later).  Refused with a
    :class:`ParameterError` naming ``what`` and the path: an existing file, a device
    (``/dev/null``), a FIFO or socket, a path under a file, an unwritable directory.
    Nothing is created here.
    """
    p = Path(path)
    if str(path) == "":
        raise ParameterError(f"{what} is empty; give a directory path")
    try:
        st = p.stat()
    except (FileNotFoundError, NotADirectoryError):
        _check_creatable_dir(p, what)
        return p
    except OSError as exc:
        raise ParameterError(f"{what} {str(p)!r} cannot be used ({exc.strerror})") from None
    if not stat.S_ISDIR(st.st_mode):
        kind = "an existing file" if stat.S_ISREG(st.st_mode) else _kind(st.st_mode)
        raise ParameterError(f"{what} {str(p)!r} is {kind}, not a directory; give a "
                             "directory (new or existing)")
    if not os.access(p, os.W_OK | os.X_OK):
        raise ParameterError(f"{what} {str(p)!r} is a directory that is not writable; "
                             "give a writable directory")
    return p


def check_output_file(path: str | os.PathLike[str], what: str = "--plot",
                      suffixes: tuple[str, ...] | None = None) -> Path:
    """Refuse an output file that cannot be written, before any work is done.

    Accepted: a new file in a writable (or creatable) directory, or an existing regular
    file (replaced).  Refused with a :class:`ParameterError` naming ``what``: a
    directory, a device (``/dev/null``), a FIFO, a path under a file, an unwritable
    directory, or (with ``suffixes``) another file suffix.
    """
    p = Path(path)
    if str(path) == "":
        raise ParameterError(f"{what} is empty; give a file path")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise ParameterError(f"{what} {str(p)!r} must end in {' or '.join(suffixes)}")
    try:
        st = p.stat()
    except (FileNotFoundError, NotADirectoryError):
        _check_creatable_dir(p, what, start=p.parent)
        return p
    except OSError as exc:
        raise ParameterError(f"{what} {str(p)!r} cannot be used ({exc.strerror})") from None
    if stat.S_ISDIR(st.st_mode):
        raise ParameterError(f"{what} {str(p)!r} is a directory; give a file path")
    if not stat.S_ISREG(st.st_mode):
        raise ParameterError(f"{what} {str(p)!r} is {_kind(st.st_mode)}; give a regular "
                             "file path")
    if not os.access(p, os.W_OK) or not os.access(p.absolute().parent, os.W_OK | os.X_OK):
        raise ParameterError(f"{what} {str(p)!r} is not writable; give a writable path")
    return p


def max_input_bytes() -> int:
    """The size cap of input files [bytes]: :data:`MAX_INPUT_ENV` if set, else the default.

    Raises :class:`ParameterError` naming the variable if it is not a whole number >= 1
    (with an optional suffix k, M, G).
    """
    raw = os.environ.get(MAX_INPUT_ENV, "").strip()
    if not raw:
        return DEFAULT_MAX_INPUT_BYTES
    text = raw.upper().removesuffix("B").removesuffix("I")
    suffix = text[-1:] if text[-1:] in "KMG" else ""
    try:
        n = int(text[: len(text) - len(suffix)]) * _SIZE_SUFFIX[suffix]
    except ValueError:
        n = 0
    if n < 1:
        raise ParameterError(f"{MAX_INPUT_ENV}={raw!r} is not a size: give a whole number "
                             "of bytes >= 1, optionally with k, M or G (e.g. 512M)")
    return n


def check_input_file(path: str | os.PathLike[str], what: str = "input file",
                     max_bytes: int | None = None) -> Path:
    """Refuse an input that is not a regular file within the size cap, without opening it.

    Raises :class:`~flowdivider.errors.InputFileError` (exit status 2) naming ``what``
    and the path: missing, a directory, a device (``/dev/zero``), a FIFO (which would
    block), a socket, or larger than ``max_bytes`` (default :func:`max_input_bytes`).
    """
    from flowdivider.errors import InputFileError

    p = Path(path)
    cap = max_input_bytes() if max_bytes is None else max_bytes
    try:
        st = p.stat()
    except (FileNotFoundError, NotADirectoryError):
        raise InputFileError(f"{what} {str(p)!r}: file not found") from None
    except OSError as exc:
        raise InputFileError(f"{what} {str(p)!r}: cannot be read ({exc.strerror})") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputFileError(f"{what} {str(p)!r} is a directory, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(f"{what} {str(p)!r} is {_kind(st.st_mode)}; only a regular "
                             "file is read")
    if st.st_size > cap:
        raise InputFileError(f"{what} {str(p)!r} is {st.st_size} bytes, above the limit of "
                             f"{cap} bytes; set {MAX_INPUT_ENV} to read a larger file")
    return p


def read_text(path: str | os.PathLike[str], what: str = "input file",
              max_bytes: int | None = None, encoding: str = "utf-8-sig") -> str:
    """The text of a regular input file, checked by :func:`check_input_file`, capped.

    The file is opened without blocking and re-checked on its descriptor (it cannot be
    swapped for a FIFO in between), at most ``max_bytes + 1`` bytes are read, and a
    byte that is not ``encoding`` (UTF-8, a byte-order mark dropped) is an
    :class:`~flowdivider.errors.InputFileError` naming the file and the byte offset.
    """
    from flowdivider.errors import InputFileError

    p = check_input_file(path, what, max_bytes)
    cap = max_input_bytes() if max_bytes is None else max_bytes
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise InputFileError(f"{what} {str(p)!r}: cannot be read ({exc.strerror})") from None
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            raise InputFileError(f"{what} {str(p)!r} is not a regular file")
        try:
            data = fh.read(cap + 1)
        except OSError as exc:
            raise InputFileError(f"{what} {str(p)!r}: cannot be read ({exc.strerror})") from None
    if len(data) > cap:
        raise InputFileError(f"{what} {str(p)!r} is larger than the limit of {cap} bytes; "
                             f"set {MAX_INPUT_ENV} to read a larger file")
    if b"\x00" in data:
        raise InputFileError(f"{what} {str(p)!r} holds binary data (a NUL byte at offset "
                             f"{data.index(0)}); expected a UTF-8 text file")
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise InputFileError(f"{what} {str(p)!r}: byte 0x{data[exc.start]:02x} at line "
                             f"{line} (offset {exc.start}) is not UTF-8; save the file as "
                             "UTF-8 text") from None
