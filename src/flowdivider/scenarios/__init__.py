"""Scenarios: the time signals (:mod:`.signals`), the load components (:mod:`.loads`),
and the named tests of the paper (:mod:`.scenario`: the standard test of Sec. 4, the rig
of Sec. 5, a ratio step) that compose them for a design."""

from flowdivider.scenarios.loads import (
    Load,
    LoadContext,
    LoadParameter,
    LoadSignals,
    LoadWithStates,
    OrificeLoad,
    SettingLoad,
    load_orifice_area,
)
from flowdivider.scenarios.scenario import (
    LOAD_BUILDERS,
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

__all__ = ["LOAD_BUILDERS", "RIG_PILOT_FRACTION", "RIG_VOLUME_FACTOR", "SCENARIO_NAMES",
           "Load", "LoadContext", "LoadParameter", "LoadSignals", "LoadWithStates",
           "OrificeLoad", "Prepared", "Scenario", "SettingLoad", "get_scenario",
           "load_orifice_area", "ratio_step", "rig_test", "standard_test",
           "stepper_rotation"]
