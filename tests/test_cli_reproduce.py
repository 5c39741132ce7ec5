"""``flowdivider reproduce`` run again onto the same ``--out`` (issue 12, item 3).

The README's first command must work twice in a row: the report is replaced (with the
same cylinders-in-step and tolerance results: both are deterministic), and the
optimisation resumes its finished run when nothing that decides it changed (no new
evaluation is logged) or starts afresh when something did
(:func:`flowdivider.report.optimisation.prepare_run_dir`).
"""

from __future__ import annotations

import json

import pytest

from flowdivider.cli.main import main
from flowdivider.errors import ParameterError
from flowdivider.optimize.runlog import read_log
from flowdivider.report.context import QUICK_TOLERANCE_SAMPLES
from flowdivider.report.optimisation import STAMP_NAME, prepare_run_dir

STAMP = {"flowdivider": "x", "budget": 60, "seed": 1}


def test_prepare_run_dir_resumes_identical_stamp(tmp_path):
    run = tmp_path / "optimisation"
    assert prepare_run_dir(run, STAMP) is False  # nothing there: a new run
    run.mkdir()
    (run / STAMP_NAME).write_text(json.dumps(STAMP))
    (run / "evaluations.jsonl").write_text("")
    assert prepare_run_dir(run, STAMP) is True
    assert (run / "evaluations.jsonl").exists()  # kept, to be resumed


def test_prepare_run_dir_starts_afresh_when_stamp_differs(tmp_path):
    run = tmp_path / "optimisation"
    run.mkdir()
    (run / STAMP_NAME).write_text(json.dumps(STAMP))
    (run / "config.json").write_text("{}")
    (run / "evaluations.jsonl").write_text("{}\n")
    (run / "pareto").mkdir()
    assert prepare_run_dir(run, {**STAMP, "seed": 2}) is False
    assert not run.exists()  # the old run of another configuration is gone


def test_prepare_run_dir_never_deletes_foreign_files(tmp_path):
    run = tmp_path / "optimisation"
    run.mkdir()
    (run / "config.json").write_text("{}")
    (run / "my_notes.txt").write_text("keep me")
    with pytest.raises(ParameterError, match="my_notes.txt"):
        prepare_run_dir(run, STAMP)
    assert (run / "my_notes.txt").read_text() == "keep me"


@pytest.mark.slow  # two quick reproductions, about 10 s each
def test_reproduce_quick_twice_onto_one_out(tmp_path, capsys):
    # old behaviour: the second run exits 2 ("already holds a run ... --resume")
    out = tmp_path / "report"
    assert main(["reproduce", "--quick", "--out", str(out), "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    n_logged = len(read_log(out / "optimisation"))
    (out / "report.html").write_text("stale")
    assert main(["reproduce", "--quick", "--out", str(out), "--json"]) == 0
    second = json.loads(capsys.readouterr().out)
    # the finished identical run was resumed: no evaluation added, the same optimum
    assert len(read_log(out / "optimisation")) == n_logged
    assert second["optimisation"]["best"] == first["optimisation"]["best"]
    assert (out / "report.html").read_text() != "stale"  # the report was replaced
    # the sections beyond the paper (issue 13) add their keys beside every earlier one
    assert {"report", "table4", "table5", "trends", "calibration", "optimisation",
            "house_of_quality", "timings", "tables", "claims", "sync",
            "tolerance"} <= set(first)
    assert set(first["sync"]) == {"A", "B", "C"}
    assert set(first["sync"]["C"]["dividers"]) == {"variable", "conventional", "ideal",
                                                   "analytic"}
    assert first["tolerance"]["samples"] == QUICK_TOLERANCE_SAMPLES
    # deterministic: the same loads give the same cylinders, the same seed the same parts
    assert second["sync"] == first["sync"]
    assert second["tolerance"]["metrics"] == first["tolerance"]["metrics"]
    # another seed decides another optimisation: it starts afresh, still exit 0
    assert main(["reproduce", "--quick", "--seed", "2", "--out", str(out), "--json"]) == 0
    capsys.readouterr()
    stamp = json.loads((out / "optimisation" / STAMP_NAME).read_text())
    assert stamp["seed"] == 2
