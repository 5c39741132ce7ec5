"""The decorators of the functions the compiled core builds into its kernels.

:data:`jitable` is numba's ``register_jitable`` (plain Python when called from Python,
compiled into the numba kernel that calls it) without the C-callable wrapper numba
otherwise builds for each such function.  The wrapper is never used here (no function
is passed as a first-class C function), yet numba compiles, optimises and links it into
every caller's library; dropping it makes the first build on a fresh machine about
0.8 s shorter (``benchmarks/bench_simulate.py``, the first-run row).

:func:`compiled_once` is for a large function that kernels built in *different
processes* call: the model's equations, called by the integrator (built by a helper
process on a cold cache) and by the static solve (built by the main one).  numba
compiles a ``jitable`` function into every process that needs it and never keeps it on
disk; the compiled callers of ``compiled_once(fn, signature)`` call instead one
disk-cached build of ``fn``, so the process that gets there second loads the first
one's build from numba's cache (``docs/model.md`` Sec. 11).
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable

from numba.core.compiler_lock import global_compiler_lock
from numba.core.typing.templates import Signature
from numba.extending import overload, register_jitable

__all__ = ["compiled_once", "jitable"]

#: ``register_jitable`` without the cfunc wrapper (``@jitable`` on a function)
jitable = register_jitable(no_cfunc_wrapper=True)


def compiled_once(fn: Callable, signature: Signature) -> Callable:
    """``fn`` (a :data:`jitable` function) with one disk-cached compiled build, for
    exactly the argument types of ``signature`` (a numba signature).

    Called from Python, the returned function runs ``fn`` itself (plain Python: the
    scipy reference backend stays free of compiled code).  Called from a numba kernel,
    it calls a ``numba.njit(signature, cache=True)`` build of ``fn``
    (:func:`flowdivider.simulation._jit.cached_build`), made on the first compile that
    needs it and cached under the stamp of every valve source: a second process, or a
    later one, loads it instead of compiling ``fn`` again.  The kernel still links that
    build's code into its own (numba links every callee), so the machine code, and every
    number it computes, is the one of ``fn`` inlined into the integrator (the build's
    numba flags are the integrator's, whichever kernel makes it:
    :func:`~flowdivider.simulation._jit.cached_build`).

    One signature, fixed: arguments numba can convert to it (a writable array where a
    read-only one is declared) are converted, others are a typing error when the
    kernel is compiled.  A second signature would be a second entry of the same cache
    file, and numba's cache is not safe when two processes add different entries of one
    function at the same moment (numba issue #4807); one signature cannot race.

    The result must be bound to the module attribute ``<fn's name>_once`` of ``fn``'s
    module (the kernels' cache keys find it there by reference).
    """
    built: list = []

    def build():
        # numba's own (re-entrant) compiler lock, held already when a kernel's typing
        # calls this: a lock of our own would be taken in the other order elsewhere
        with global_compiler_lock:
            if not built:
                from flowdivider.simulation._jit import cached_build

                if getattr(sys.modules.get(call.__module__), call.__name__, None) is not call:
                    raise TypeError(f"compiled_once({fn.__name__}) must be bound to "
                                    f"{call.__module__}.{call.__name__}")
                built.append(cached_build(fn, signature))
            return built[0]

    @functools.wraps(fn)
    def call(*args):
        return fn(*args)

    call.__name__ = call.__qualname__ = f"{fn.__name__}_once"

    @overload(call, strict=False, jit_options={"no_cfunc_wrapper": True})
    def _compiled(*args):
        once = build()

        def impl(*args):  # pragma: no cover - compiled
            return once(*args)

        return impl

    return call
