"""Plain-text output shared by the command line and the library's ``to_text`` methods."""

from __future__ import annotations

from collections.abc import Sequence


def table(rows: Sequence[Sequence[object]], header: Sequence[object] | None = None) -> str:
    """A plain aligned text table: columns separated by two spaces, a rule under the
    header."""
    all_rows = ([tuple(header)] if header else []) + [tuple(r) for r in rows]
    if not all_rows:
        return ""
    widths = [max(len(str(r[i])) for r in all_rows) for i in range(len(all_rows[0]))]
    lines = []
    for j, r in enumerate(all_rows):
        lines.append("  ".join(str(c).ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
        if header and j == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)
