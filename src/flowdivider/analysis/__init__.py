"""Analysis of responses and of the linearised valve: the paper's error metrics
(:mod:`.metrics`), recorded data (:mod:`.measured`), stability (:mod:`.stability`)."""
