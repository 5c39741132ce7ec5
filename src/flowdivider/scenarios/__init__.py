"""Scenarios: the time signals (:mod:`.signals`), the load components (:mod:`.loads`),
the recipe that composes them for a design (:mod:`.scenario`: ``Scenario.prepare``) and
the named tests (:mod:`.named`: the paper's standard test of Sec. 4, the rig of Sec. 5, a
ratio step; :mod:`.sync`: two cylinders kept in step)."""

from flowdivider.scenarios.loads import (
    CylinderCircuit,
    CylinderLoad,
    Load,
    LoadContext,
    LoadParameter,
    LoadSignals,
    LoadWithStates,
    OrificeLoad,
    SettingLoad,
    connect_loads,
    load_orifice_area,
)
from flowdivider.scenarios.named import (
    RIG_PILOT_FRACTION,
    RIG_VOLUME_FACTOR,
    get_scenario,
    ratio_step,
    rig_test,
    standard_test,
    stepper_rotation,
)
from flowdivider.scenarios.scenario import (
    DIVIDERS,
    LOAD_BUILDERS,
    SCENARIO_NAMES,
    Prepared,
    Scenario,
)
from flowdivider.scenarios.sync import sync_stroke_time, sync_test

__all__ = ["DIVIDERS", "LOAD_BUILDERS", "RIG_PILOT_FRACTION", "RIG_VOLUME_FACTOR",
           "SCENARIO_NAMES", "CylinderCircuit", "CylinderLoad", "Load", "LoadContext",
           "LoadParameter", "LoadSignals", "LoadWithStates", "OrificeLoad", "Prepared",
           "Scenario", "SettingLoad", "connect_loads", "get_scenario", "load_orifice_area",
           "ratio_step", "rig_test", "standard_test", "stepper_rotation",
           "sync_stroke_time", "sync_test"]
