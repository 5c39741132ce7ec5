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
import numba
import numpy as np
from flowdivider import model as m
from flowdivider.design import ValveDesign
from flowdivider.model import N_INPUTS, N_PARAMS, N_STATES, build_params
value = None
if sys.argv[1] == "rhs":
    from flowdivider.simulation.fast import rhs_compiled
    rhs_compiled(np.ones(N_STATES), np.ones(N_PARAMS), np.ones(N_INPUTS))
elif sys.argv[1] == "residual":
    from flowdivider.simulation._newton import _residual_kernel
    _residual_kernel(np.zeros(10), np.ones(N_PARAMS), np.ones(N_INPUTS), 0.0, np.zeros(N_STATES))
else:  # the load's time constant zero: a division by zero in the load's pressure law
    d = ValveDesign()
    p = build_params(d)
    p[m.P_TAU] = 0.0
    y = np.linspace(0.1, 1.0, N_STATES) * m.STATE_SCALE
    u = np.zeros(N_INPUTS)
    u[m.U_QS], u[m.U_PHI], u[m.U_PC1] = d.Qs_nom, 0.5, 1e5
    if sys.argv[1] == "plain_tau0":  # a kernel with numba's default flags makes the build
        @numba.njit
        def kernel(y, p, u, dy, out):
            m.model_eval_once(y, p, u, dy, out)
        dy = np.empty(N_STATES)
        kernel(y, p, u, dy, np.empty(m.N_OUTPUTS))
    else:
        from flowdivider.simulation.fast import rhs_compiled
        dy = rhs_compiled(y, p, u)
    value = float(dy[m.S_PC1])
print(json.dumps([compiled, value]))
"""


def _probe(env, which):
    run = subprocess.run([sys.executable, "-c", _PROBE, which], env=env,
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout.splitlines()[-1])


def _fresh_cache(tmp_path):
    return {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba"),
            "FLOWDIVIDER_PRECOMPILE_CHILD": "1"}


def test_a_second_process_loads_the_model_instead_of_compiling_it(tmp_path):
    """Two processes on one fresh numba cache, each compiling a different kernel that
    calls the model's equations (the linearisation's right-hand side, then the static
    solve's residual): the first builds them (``once_model_eval``, typing
    ``model_eval``), the second compiles its own kernel but not the equations, which
    it loads from the first one's build."""
    env = _fresh_cache(tmp_path)
    (first, _), (second, _) = _probe(env, "rhs"), _probe(env, "residual")
    assert "model_eval" in first and any(n.startswith("once_model_eval") for n in first)
    assert any(n.startswith("residual_kernel") for n in second)
    assert "model_eval" not in second
    assert not any(n.startswith("once_model_eval") for n in second)


def test_the_build_has_the_integrators_semantics_whichever_kernel_makes_it(tmp_path):
    """numba's cache keys a build by signature and code, not by its flags, and a build
    made inside a kernel's compile takes the flags that kernel leaves unset: the cached
    equations set their own, the integrator's (numpy's division semantics).  A load with
    a zero time constant divides by zero in the load's pressure law: ``-inf``, never
    ``ZeroDivisionError``, both in a kernel with numba's default flags that makes the
    build and, in a second process, in the linearisation's right-hand side that loads
    it (before the flags were set, the second raised)."""
    env = _fresh_cache(tmp_path)
    (first, plain), (second, rhs) = _probe(env, "plain_tau0"), _probe(env, "rhs_tau0")
    assert any(n.startswith("once_model_eval") for n in first)
    assert not any(n.startswith("once_model_eval") for n in second)
    assert plain == rhs == -np.inf
