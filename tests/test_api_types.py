"""The Python API refuses wrong types with a ParameterError naming the argument
(issue 12, item 9), and ``simulate_batch`` reports every per-design failure of any kind
while completing the rest."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import flowdivider as fd
from flowdivider.errors import ParameterError
from flowdivider.scenarios.scenario import Scenario
from flowdivider.simulation.result import RunStatus

T3 = fd.ValveDesign()
# a short fixed record keeps the runs cheap; the checks here are about types, not physics
SHORT = fd.standard_test(t_end=0.8)


# ---------------------------------------------------------------- ValveDesign
@pytest.mark.parametrize("value", ["0.5", None, True, 1 + 0j, [0.5]])
def test_replace_with_non_real_refused_naming_the_field(value):
    # old: dataclasses.replace(d, mass="0.5") built a design holding a string
    with pytest.raises(ParameterError, match=r"^mass = .* must be a real number"):
        dataclasses.replace(T3, mass=value)


def test_construction_checks_types_too():
    with pytest.raises(ParameterError, match=r"^r = '0.0133' must be a real number"):
        fd.ValveDesign(r="0.0133")


def test_integers_and_numpy_reals_accepted_and_stored_as_float():
    d = dataclasses.replace(T3, n_notch=np.int64(6), mass=np.float32(0.5), F_c=4)
    assert type(d.n_notch) is float and d.n_notch == 6.0
    assert type(d.mass) is float and d.mass == pytest.approx(0.5)
    assert type(d.F_c) is float
    # --set and with_values still take strings from the command line
    assert T3.with_overrides(["mass=0.5"]).mass == 0.5


# ---------------------------------------------------------------- simulate
def test_simulate_accepts_a_scenario_name():
    # old: AttributeError ('str' object has no attribute 'prepare')
    by_name = fd.simulate(T3, "ratio-step", backend="fast")
    assert isinstance(by_name.scenario, Scenario)
    # the default ratio step (its record may have been extended until steady)
    assert by_name.scenario.name == "ratio-step"
    assert by_name.scenario.phi_frac_after == fd.ratio_step().phi_frac_after


def test_simulate_standard_by_name_equals_the_object():
    a = fd.simulate(T3, "standard")
    b = fd.simulate(T3, fd.standard_test())
    assert a.metrics["ess_percent"] == b.metrics["ess_percent"]


@pytest.mark.parametrize("kwargs, name", [
    (dict(design="T3"), "design"),
    (dict(design={"r": 0.013}), "design"),
    (dict(scenario="nosuch"), "scenario"),
    (dict(scenario=3), "scenario"),
    (dict(backend=None), "backend"),
    (dict(backend=["fast"]), "backend"),
    (dict(effects="ideal"), "effects"),
    (dict(rtol="1e-6"), "rtol"),
    (dict(rtol=0.0), "rtol"),
    (dict(atol="x"), "atol"),
    (dict(metrics="yes"), "metrics"),
])
def test_simulate_wrong_types_refused_naming_the_argument(kwargs, name):
    with pytest.raises(ParameterError, match=rf"^{name}\b"):
        fd.simulate(**kwargs)


# ---------------------------------------------------------------- simulate_batch
@pytest.mark.parametrize("designs", [None, 3, "designs", T3, {"r": 0.013}])
def test_simulate_batch_wrong_container_refused(designs):
    # old: simulate_batch(None) raised TypeError (len of None)
    with pytest.raises(ParameterError, match=r"designs"):
        fd.simulate_batch(designs)


@pytest.mark.parametrize("kwargs, name", [
    (dict(scenario=1.0), "scenario"), (dict(backend="slow"), "backend"),
    (dict(chunk=0), "chunk"), (dict(chunk=True), "chunk"), (dict(parallel="no"), "parallel"),
    (dict(keep_series=None), "keep_series"),
])
def test_simulate_batch_wrong_options_refused(kwargs, name):
    with pytest.raises(ParameterError, match=rf"^{name}\b"):
        fd.simulate_batch([T3], **kwargs)


@pytest.mark.parametrize("backend", ["fast", "scipy"])
def test_batch_reports_tiny_fo_and_a_wrong_entry_and_completes_the_rest(backend):
    # old: the Fo = 1e-9 design raised ValueError (math domain error) out of the whole
    # batch, and a non-design entry raised (or, None, ran the default design)
    designs = [T3, dataclasses.replace(T3, Fo=1e-9), "not a design", None,
               dataclasses.replace(T3, r=14e-3)]
    b = fd.simulate_batch(designs, SHORT, backend=backend)
    assert list(b.status) == [RunStatus.OK, RunStatus.REFUSED, RunStatus.REFUSED,
                              RunStatus.REFUSED, RunStatus.OK]
    assert "Fo = 1e-09" in b.messages[1]
    assert "designs[2]" in b.messages[2] and "str" in b.messages[2]
    assert "designs[3]" in b.messages[3] and "NoneType" in b.messages[3]
    assert b.summaries[0] is not None and b.summaries[4] is not None
    assert b.summaries[1] is None and np.isnan(b.metric("ess_percent")[1])


def test_batch_reports_a_failure_of_any_kind(monkeypatch):
    # a design whose preparation fails with a non-flowdivider exception (here an
    # arithmetic error planted in the scenario) is reported, named by its type
    real_prepare = Scenario.prepare

    def prepare(self, design=None, effects=None):
        if design is not None and design.mass == 0.5:
            raise ZeroDivisionError("planted")
        return real_prepare(self, design, effects)

    monkeypatch.setattr(Scenario, "prepare", prepare)
    b = fd.simulate_batch([T3, dataclasses.replace(T3, mass=0.5)], SHORT, backend="fast")
    assert list(b.status) == [RunStatus.OK, RunStatus.REFUSED]
    assert b.messages[1] == "ZeroDivisionError: planted"


def test_batch_accepts_a_generator_and_a_scenario_name():
    b = fd.simulate_batch((d for d in [T3]), "standard")
    assert list(b.status) == [RunStatus.OK]
