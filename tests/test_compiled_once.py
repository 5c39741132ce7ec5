"""``compiled_once``: one disk-cached build of the model's equations for every kernel.

What it promises (:mod:`flowdivider.jitable`): from Python the plain function runs;
from a kernel, one build for one fixed signature, cached on disk, so that a second
process loads it instead of compiling the equations again (the first build on a fresh
machine compiles them once instead of twice, ``docs/model.md`` Sec. 11).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numba
import numpy as np
import pytest
from numba.core import types as nbtypes

from flowdivider import model
from flowdivider.jitable import compiled_once, jitable


def _point():
    from flowdivider.design import ValveDesign
    from flowdivider.model import build_params

    d = ValveDesign()
    y = np.linspace(0.1, 1.0, model.N_STATES) * model.STATE_SCALE
    y[model.S_X] = 1e-4
    u = np.full(model.N_INPUTS, 0.0)
    u[model.U_QS], u[model.U_PHI] = d.Qs_nom, 0.5
    return y, build_params(d), u


def test_from_python_it_is_the_plain_function_and_compiled_its_signature_is_fixed():
    """A strided (layout 'A') state: Python runs ``model_eval`` on it (the same numbers
    as on a contiguous copy); a kernel passing it is refused when compiled, because the
    one build takes contiguous vectors only (a second signature could race in numba's
    cache, numba issue #4807)."""
    y, p, u = _point()
    wide = np.zeros((model.N_STATES, 2))
    wide[:, 0] = y
    strided = wide[:, 0]
    assert not strided.flags.c_contiguous
    dy, out = np.empty(model.N_STATES), np.empty(model.N_OUTPUTS)
    dy_ref, out_ref = np.empty(model.N_STATES), np.empty(model.N_OUTPUTS)
    model.model_eval_once(strided, p, u, dy, out)
    model.model_eval(y.copy(), p, u, dy_ref, out_ref)
    assert np.array_equal(dy, dy_ref) and np.array_equal(out, out_ref)

    @numba.njit
    def kernel(y, p, u, dy, out):
        model.model_eval_once(y, p, u, dy, out)

    kernel(y, p, u, dy, out)  # contiguous and writable: converted to the signature
    assert np.array_equal(dy, dy_ref) and np.array_equal(out, out_ref)
    with pytest.raises(numba.core.errors.TypingError):
        kernel(strided, p, u, dy, out)


@jitable
def _twice(a, b):
    for i in range(a.size):
        b[i] = 2.0 * a[i]


_VEC = nbtypes.Array(nbtypes.float64, 1, "C")
_twice_unbound = compiled_once(_twice, nbtypes.void(_VEC, _VEC))


def test_it_must_be_bound_to_its_name():
    """Kernels that call it are cached under a hash of what they reference, which finds
    it by reference only under ``<name>_once``; any other binding is refused at the
    first compile, with the name to use."""
    a, b = np.ones(3), np.zeros(3)
    _twice_unbound(a, b)  # from Python: the plain function
    assert np.array_equal(b, 2.0 * a)

    @numba.njit
    def kernel(a, b):
        _twice_unbound(a, b)

    with pytest.raises(Exception, match=r"must be bound to .*_twice_once"):
        kernel(a, b)


_PROBE = r"""
import json, sys
from numba.core import event
compiled = []
class Listener(event.Listener):
    def on_start(self, e):
        compiled.append(e.data["dispatcher"].py_func.__name__)
    def on_end(self, e):
        pass
event.register("numba:compile", Listener())
import numpy as np
from flowdivider.model import N_INPUTS, N_PARAMS, N_STATES
if sys.argv[1] == "rhs":
    from flowdivider.simulation.fast import rhs_compiled
    rhs_compiled(np.ones(N_STATES), np.ones(N_PARAMS), np.ones(N_INPUTS))
else:
    from flowdivider.simulation._newton import _residual_kernel
    _residual_kernel(np.zeros(10), np.ones(N_PARAMS), np.ones(N_INPUTS), 0.0, np.zeros(N_STATES))
print(json.dumps(compiled))
"""


def test_a_second_process_loads_the_model_instead_of_compiling_it(tmp_path):
    """Two processes on one fresh numba cache, each compiling a different kernel that
    calls the model's equations (the linearisation's right-hand side, then the static
    solve's residual): the first compiles ``model_eval``, the second compiles its own
    kernel but not ``model_eval``, which it loads from the first one's build."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba"),
           "FLOWDIVIDER_PRECOMPILE_CHILD": "1"}

    def compiled_by(which):
        run = subprocess.run([sys.executable, "-c", _PROBE, which], env=env,
                             capture_output=True, text=True, timeout=600)
        assert run.returncode == 0, run.stderr
        return json.loads(run.stdout.splitlines()[-1])

    first, second = compiled_by("rhs"), compiled_by("residual")
    assert "model_eval" in first
    assert any(n.startswith("residual_kernel") for n in second)
    assert "model_eval" not in second
