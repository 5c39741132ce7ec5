"""numba on-disk cache guards for the compiled core.

numba caches a compiled function keyed on the file that *defines* it (its path and
modification stamp) and on its closure variables; it does not notice edits to the
functions it calls.  A kernel of the core inlines code from several files (the model,
the physics, the residual in ``steady.py``, the interpolator in ``scenarios/signals.py``,
the Rosenbrock pieces), so every kernel is made by a factory that closes over a *stamp* of
those files (:func:`source_key`) and references it (:func:`stamp`): numba hashes the
closure variables into the cache key, so editing any of the files recompiles instead of
silently reusing stale machine code.

A second problem with factory-made kernels: numba names a compiled function by its
qualified name plus a per-process counter, so two closures of one factory cached by
different processes can get the same symbol, and a process that loads both links one
kernel to the other's code.  :func:`tagged` renames each function with a :func:`tag`
that depends on what the factory specialises it to.

A first run compiles the core (about 9-10 s on two cores) before it prints anything:
:func:`install_compile_notice` (installed on import) prints :data:`COMPILE_NOTICE` on
stderr once per process, when numba starts compiling the first disk-cached flowdivider
kernel, i.e. only on a cold cache (numba fires its ``numba:compile`` event after a
cache miss, never for a kernel loaded from the cache).  The same moment runs the
:data:`COLD_CACHE_HOOKS`: :mod:`flowdivider.simulation.fast` uses one to build the
integrator kernel in a second process while this one builds the rest
(:func:`flowdivider.simulation.fast.start_parallel_build`; a simulation that finds the
cache cold before anything compiled builds the integrator itself and a second process
the rest).
"""

from __future__ import annotations

import hashlib
import sys
import threading
from collections.abc import Callable, Iterable
from pathlib import Path

import numba
from numba.core import event as _numba_event

from flowdivider.jitable import jitable

__all__ = ["COMPILE_NOTICE", "cached_build", "combine_keys", "core_sources",
           "install_compile_notice", "model_sources", "source_key", "stamp", "tag", "tagged",
           "valve_sources"]

_PKG = Path(__file__).resolve().parent.parent


def source_key(paths: Iterable[str | Path]) -> float:
    """A stamp of source files: 48 bits of their SHA-256, as an exact float [-].

    A file that cannot be read contributes its name instead (so a missing file still
    gives a stable, different key).
    """
    h = hashlib.sha256()
    for f in paths:
        try:
            h.update(Path(f).read_bytes())
        except OSError:
            h.update(str(f).encode())
    return float(int.from_bytes(h.digest()[:6], "little"))


def combine_keys(*keys: float) -> float:
    """One stamp from several (order matters), in the form of :func:`source_key`."""
    h = hashlib.sha256(repr(tuple(float(k) for k in keys)).encode())
    return float(int.from_bytes(h.digest()[:6], "little"))


def model_sources() -> list[Path]:
    """The files whose code the valve kernels inline besides the integrator's own:
    ``model.py``, ``model_jacobian.py``, ``physics/*.py`` and ``steady.py`` (the ideal
    guess and the one equilibrium residual)."""
    return [_PKG / "model.py", _PKG / "model_jacobian.py",
            *sorted((_PKG / "physics").glob("*.py")), _PKG / "steady.py"]


def core_sources() -> list[Path]:
    """The files of the generic compiled core that every kernel inlines: the decorator's
    module (``jitable.py``), this module, the linear algebra, the Rosenbrock
    (Rodas5P) pieces, kernel factories and integrator and the one input interpolator
    (``scenarios/signals.py``)."""
    sim = _PKG / "simulation"
    return [_PKG / "jitable.py", sim / "_jit.py", sim / "_linalg.py", sim / "_rosenbrock_steps.py",
            sim / "_rosenbrock_kernel.py", sim / "rosenbrock.py",
            _PKG / "scenarios" / "signals.py"]


def valve_sources() -> list[Path]:
    """Every file a valve kernel (integrator, Newton, outputs) may inline: the model
    sources, the core sources and the valve binding modules (``fast.py``,
    ``_newton.py``, ``_outputs.py``).  One list for all of them: an edit to any
    recompiles every valve kernel, the safe side of the trade."""
    sim = _PKG / "simulation"
    return [*model_sources(), *core_sources(), sim / "fast.py", sim / "_newton.py",
            sim / "_outputs.py"]


def tag(*parts) -> str:
    """A short, stable name suffix (12 hex digits) for the functions a factory compiles."""
    return hashlib.sha256(repr(parts).encode()).hexdigest()[:12]


def tagged(suffix: str, decorator: Callable) -> Callable:
    """Rename a factory-made function with ``suffix``, then apply the numba ``decorator``
    (see the module docstring for why)."""
    def wrap(fn):
        fn.__name__ = f"{fn.__name__}_{suffix}"
        fn.__qualname__ = f"{fn.__qualname__}_{suffix}"
        return decorator(fn)
    return wrap


def cached_build(fn: Callable, signature):
    """The disk-cached numba build of the ``jitable`` ``fn`` for the one numba
    ``signature`` that compiled callers of :func:`flowdivider.jitable.compiled_once`
    call: a closure over the stamp of every valve source (:func:`valve_sources`: an edit
    to any of them recompiles it), renamed after ``fn`` (:func:`tagged`), compiled (or
    loaded) now.  Without the CPython and C wrappers: only kernels call it.

    Every flag numba would otherwise take from the kernel being compiled when the build
    is made (``error_model``, ``nrt``, ``fastmath``, ``forceinline``) is set here: numba's
    cache key holds the signature and the code, not the flags, so the first caller's
    would stay with the cached build for every later caller and process.  They are the
    integrator's and the static solve's: numpy's division semantics (``inf``/``nan``,
    never ``ZeroDivisionError``), no reference counting (``fn`` allocates nothing)."""
    key = source_key(valve_sources())
    # the one function of any arity: numba types *args as one tuple argument
    star = signature.return_type(numba.types.Tuple(tuple(signature.args)))

    @tagged(f"{fn.__name__}_{tag('once', fn.__module__, fn.__qualname__, key)}",
            numba.njit(star, cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True,
                       error_model="numpy", _nrt=False, fastmath=False, forceinline=False))
    def once(*args):  # pragma: no cover - compiled
        stamp(key)
        return fn(*args)

    return once


@jitable
def stamp(key):
    """No-op that returns ``key``.  Calling it from a kernel makes ``key`` a closure
    variable of that kernel, which numba hashes into the cache key."""
    return key


#: the line on stderr while the compiled core builds (a cold numba cache)
COMPILE_NOTICE = ("flowdivider: compiling the simulation core (once, up to about 15 s; later "
                  "runs load it from the cache) ...")

#: called once per process, with the dispatcher, when the first disk-cached flowdivider
#: function is compiled (a cold cache); a hook's failure is ignored (a courtesy only)
COLD_CACHE_HOOKS: list[Callable[[object], None]] = []


class _CompileNotice(_numba_event.Listener):
    """Prints :data:`COMPILE_NOTICE` once per process, when numba starts compiling a
    disk-cached function of flowdivider (numba fires ``numba:compile`` only after a
    cache miss)."""

    def __init__(self) -> None:
        self.printed = False
        self._lock = threading.Lock()

    def on_start(self, event) -> None:
        if self.printed:
            return
        disp = (event.data or {}).get("dispatcher")
        module = getattr(getattr(disp, "py_func", None), "__module__", "") or ""
        cached = type(getattr(disp, "_cache", None)).__name__ not in ("NullCache", "NoneType")
        if not (module.startswith("flowdivider.") and cached):
            return
        if not self.announce():
            return
        for hook in list(COLD_CACHE_HOOKS):
            try:
                hook(disp)
            except Exception:  # noqa: BLE001 - a speed-up only; the compile goes on
                pass

    def on_end(self, event) -> None:
        pass

    def announce(self) -> bool:
        """Print :data:`COMPILE_NOTICE` unless it was printed already in this process;
        whether this call printed it."""
        with self._lock:
            if self.printed:
                return False
            self.printed = True
        try:
            print(COMPILE_NOTICE, file=sys.stderr, flush=True)
        except (OSError, ValueError):  # a closed stderr: the notice is only a courtesy
            pass
        return True


_NOTICE: _CompileNotice | None = None


def install_compile_notice() -> _CompileNotice:
    """Register the once-per-process compile notice (idempotent); the listener."""
    global _NOTICE
    if _NOTICE is None:
        _NOTICE = _CompileNotice()
        _numba_event.register("numba:compile", _NOTICE)
    return _NOTICE


install_compile_notice()
