"""The decorator of every function the compiled core inlines into its kernels.

:data:`jitable` is numba's ``register_jitable`` (plain Python when called from Python,
compiled into the numba kernel that calls it) without the C-callable wrapper numba
otherwise builds for each such function.  The wrapper is never used here (no function
is passed as a first-class C function), yet numba compiles, optimises and links it into
every caller's library; dropping it makes the first build on a fresh machine about
0.8 s shorter (``benchmarks/bench_simulate.py``, the first-run row).
"""

from __future__ import annotations

from numba.extending import register_jitable

__all__ = ["jitable"]

#: ``register_jitable`` without the cfunc wrapper (``@jitable`` on a function)
jitable = register_jitable(no_cfunc_wrapper=True)
