"""The numba cache stamps cover every file whose code a cached kernel inlines.

numba keys a cached function on its own file (and closure variables) only; the kernels
close over a stamp of the files they inline (:mod:`flowdivider.simulation._jit`), so a
file missing from a stamp would let an edit of it reuse stale machine code.  These
tests derive what must be stamped from the sources themselves (who uses the decorator,
who imports whom), not from a list kept beside the stamps.
"""

from __future__ import annotations

import ast
from pathlib import Path

import flowdivider
from flowdivider.analysis import _metrics_core
from flowdivider.simulation import _summary_core
from flowdivider.simulation._jit import valve_sources

PKG = Path(flowdivider.__file__).resolve().parent
#: kernels with stamps of their own: they inline nothing of the valve
SELF_CONTAINED = {_metrics_core: _metrics_core._sources(),
                  _summary_core: _summary_core._sources()}


def _flowdivider_imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    return {n.module for n in ast.walk(tree)
            if isinstance(n, ast.ImportFrom) and n.module and n.module.startswith("flowdivider")}


def _jitable_users() -> set[Path]:
    return {f.resolve() for f in PKG.rglob("*.py")
            if "jitable" in _flowdivider_imports_names(f)}


def _flowdivider_imports_names(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    return {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)
            and n.module == "flowdivider.jitable" for a in n.names}


def test_every_module_with_inlined_functions_is_in_the_valve_stamp():
    users = _jitable_users()
    assert len(users) > 10  # the scan found the decorated modules (model, physics, ...)
    own = {Path(mod.__file__).resolve() for mod in SELF_CONTAINED}
    stamped = {Path(f).resolve() for f in valve_sources()}
    assert (users - own) <= stamped, sorted(str(f) for f in users - own - stamped)
    assert PKG / "jitable.py" in stamped  # the decorator's options shape the code too


def test_self_contained_kernels_stamp_all_they_inline():
    for mod, sources in SELF_CONTAINED.items():
        stamped = {Path(f).resolve() for f in sources}
        path = Path(mod.__file__).resolve()
        assert path in stamped
        for name in _flowdivider_imports(path):  # every flowdivider module it imports
            target = PKG.parent / (name.replace(".", "/") + ".py")
            assert target.resolve() in stamped, (mod.__name__, name)
