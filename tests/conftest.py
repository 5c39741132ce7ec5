"""Test-suite settings shared by every test module.

Hypothesis: the property tests draw the same examples on every run (``derandomize``:
seeded from each test's own source), so a run of the suite, and CI on a clean
checkout, passes or fails on the code alone, never on a lucky draw.  To explore with
fresh random examples (new edge cases, as the notch-area rounding one found on
2026-12-15), run ``FLOWDIVIDER_HYPOTHESIS=explore python -m pytest``; pin what it finds
with ``@example``.
"""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("deterministic", derandomize=True, database=None)
settings.register_profile("explore")
settings.load_profile(os.environ.get("FLOWDIVIDER_HYPOTHESIS", "deterministic"))
