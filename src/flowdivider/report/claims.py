"""Statements the report makes about the numbers in its own tables, kept checkable.

A sentence such as "%E_ss depends most on PoPt" or "raising dPt lowers %E_ss" is a
fact about a table of the report.  Written by hand it can contradict the table beside
it (issue 13: a sentence had the sign of PoPt's effect on %E_ss wrong).  So every such
sentence is generated *from* the numbers, and recorded as a :class:`Claim`: its text,
the table(s) it refers to (by the name given to :meth:`Report.table
<flowdivider.report.html.Report.table>`), a ``kind`` from :data:`KINDS` and the
arguments that say exactly what is asserted, and ``holds`` (whether the text asserts
the property or its absence, e.g. a trend reported as *not* reproduced).

``reproduce.json`` carries every claim and every named table as displayed
(``claims``, ``tables``), so a test can check each claim against the table it refers
to, reading only the printed cells (``tests/test_report_claims.py``).

Rows are addressed by their index in the table (or in the tables, concatenated, in the
order given), columns by their header text.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

#: what each kind of claim asserts (the cells are read as the first number they show)
KINDS = {
    "sign": "cell (row, column) has the sign `sign` (+1 or -1)",
    "abs_below": "|cell (row, column)| < limit",
    "all_sign": "every cell of `column` over `rows` has the sign `sign`",
    "count_sign": "exactly `count` cells of `column` over `rows` have the sign `sign`",
    "same_sign": "in every row of `rows`, `column` and `other` have the same sign",
    "all_abs_below": "every |cell| of `column` over `rows` is < limit",
    "all_abs_above": "every |cell| of `column` over `rows` is > limit",
    "all_equal": "every cell of `column` over `rows` reads exactly `value`",
    "largest_abs_in_column": "over `rows`, row `row` has the largest |cell| of `column`",
    "top_abs_in_row": "`columns` (in that order) are the largest |cells| of row `row` "
                      "among `among`, in decreasing order",
    "monotonic": "`column` over `rows` changes strictly in `direction` (+1 rising, -1 "
                 "falling) from each row to the next",
    "monotonic_cell": "the ' / '-separated numbers of cell (row, column) change strictly "
                      "in `direction`, each step by more than the relative `min_step`",
    "greater": "cell (row, column) > cell (other_row, column)",
    "agree": "over `rows`, max - min of `column` <= rel * max(min, floor)",
    "above": "cell (row, column) > limit",
    "at_edge": "cell (row, column), a position in the search box [%], is <= tol or "
               ">= 100 - tol",
}


@dataclass(frozen=True)
class Claim:
    """One sentence of the report about its tables, and what exactly it asserts.

    Attributes
    ----------
    text : str
        The sentence (or clause) as printed; empty when the statement is carried by
        the sentence of a neighbouring claim or by a cell of the table itself (a
        trend table's "reproduced?").
    tables : tuple of str
        Names of the table(s) it refers to; rows concatenate in this order.
    kind : str
        A key of :data:`KINDS`.
    args : dict
        The kind's arguments (``row``, ``column``, ``rows``, ``sign``, ...).
    holds : bool
        True if the text asserts the property, False if it asserts its absence.
    """

    text: str
    tables: tuple[str, ...]
    kind: str
    args: dict[str, Any] = field(default_factory=dict)
    holds: bool = True

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"claim kind {self.kind!r} is not one of {', '.join(KINDS)}")

    def to_dict(self) -> dict[str, Any]:
        return {"text": self.text, "tables": list(self.tables), "kind": self.kind,
                "args": dict(self.args), "holds": self.holds}


def claim(text: str, tables: str | Sequence[str], kind: str, *, holds: bool = True,
          **args: Any) -> Claim:
    """A :class:`Claim` (``tables`` one name or several; ``rows`` given as a list)."""
    names = (tables,) if isinstance(tables, str) else tuple(tables)
    if "rows" in args and args["rows"] is not None:
        args["rows"] = [int(i) for i in args["rows"]]
    return Claim(text=text, tables=names, kind=kind, args=args, holds=bool(holds))


def sign_of(v: float) -> int:
    """+1, -1 or 0."""
    return (v > 0) - (v < 0)


def effect_word(s: float, up: str = "raises", down: str = "lowers") -> str:
    """The verb for an effect of sign ``s``: ``up`` for positive, ``down`` for negative."""
    return up if s > 0 else down


def join_words(items: Sequence[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    items = list(items)
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


__all__ = ["KINDS", "Claim", "claim", "effect_word", "join_words", "sign_of"]
