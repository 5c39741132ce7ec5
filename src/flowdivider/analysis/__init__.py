"""Analysis of responses and of the linearised valve.

* :mod:`.metrics` - the paper's step-test error metrics (Eqs. 7-14), one vectorised core
  over many records (``step_metrics`` is its one-row case);
* :mod:`.measured` - recorded responses from CSV, repeatability (Figs. 11-12);
* :mod:`.linearization` - operating point, then the linear system at a given state
  (``linearize_state``) or at the design point (``linearize``);
* :mod:`.friction_linear` - how friction enters a linearisation;
* :mod:`.routh` - exact characteristic polynomial and the Routh-Hurwitz test;
* :mod:`.stability` - eigenvalues, damping (``damp``) and the stability verdict;
* :mod:`.stability_map` - verdicts over spool angle and flow;
* :mod:`.oscillation` - sustained oscillation in a response.
"""
