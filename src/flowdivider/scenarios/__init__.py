"""Scenarios: the time signals (:mod:`.signals`), and the named tests of the paper
(:mod:`.scenario`: the standard test of Sec. 4, the rig of Sec. 5, a ratio step)."""

from flowdivider.scenarios.scenario import (
    RIG_PILOT_FRACTION,
    RIG_VOLUME_FACTOR,
    SCENARIO_NAMES,
    Prepared,
    Scenario,
    get_scenario,
    ratio_step,
    rig_test,
    standard_test,
    stepper_rotation,
)

__all__ = ["RIG_PILOT_FRACTION", "RIG_VOLUME_FACTOR", "SCENARIO_NAMES", "Prepared",
           "Scenario", "get_scenario", "ratio_step", "rig_test", "standard_test",
           "stepper_rotation"]
