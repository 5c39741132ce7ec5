"""The report page (issue 13): numbered sections with references resolved at the end
(so sections can be added without renumbering text), every table in its own scrolling
box, named tables and claims kept for checking, the right citation, and provenance
versions read from the installed distributions."""

from __future__ import annotations

import pytest

from flowdivider.report.claims import claim
from flowdivider.report.html import Cell, Report


def test_sections_are_numbered_and_references_resolve_forwards(tmp_path):
    rep = Report("t")
    assert rep.section("First", "one") == 1
    rep.p(f"See {rep.ref('two')} for more.")  # a later section
    assert rep.section("Second", "two") == 2
    text = rep.write(tmp_path / "r.html").read_text()
    assert '<h2 id="one">1. First</h2>' in text and '<h2 id="two">2. Second</h2>' in text
    assert "See Section 2 for more." in text and "{{section:" not in text


def test_an_unknown_reference_or_table_is_an_error(tmp_path):
    rep = Report("t")
    rep.p(f"See {rep.ref('nowhere')}.")
    with pytest.raises(ValueError, match="unknown section 'nowhere'"):
        rep.write(tmp_path / "r.html")
    rep = Report("t")
    rep.claim(claim("x is positive", "missing", "sign", row=0, column="x", sign=1))
    with pytest.raises(ValueError, match="unknown table"):
        rep.write(tmp_path / "r.html")


def test_tables_scroll_in_their_own_box_and_are_kept_by_name(tmp_path):
    rep = Report("t")
    rep.table(["a", "b"], [["1", Cell("2", "off")]], name="t1", title="caption")
    text = rep.write(tmp_path / "r.html").read_text()
    assert '<div class="scroll"><table><caption>caption</caption>' in text
    assert '<td class="off">2</td>' in text
    assert ".scroll { max-width: 100%; overflow-x: auto;" in text
    assert rep.tables["t1"].to_dict() == {"title": "caption", "header": ["a", "b"],
                                          "rows": [["1", "2"]]}
    with pytest.raises(ValueError, match="used twice"):
        rep.table(["a"], [["1"]], name="t1")


def test_the_seed_paper_is_cited_with_its_title_and_authors():
    # issue 13 item 10; the title page of the paper (/work/shared/paper): "Optimization
    # and experimental verification of a variable ratio flow divider valve", Travis Wiens,
    # Richard Burton, Greg Schoenau, Jian Ruan
    from flowdivider.report.context import ReproduceConfig
    from flowdivider.report.reproduce import _introduction

    rep = Report("t")
    _introduction(rep, ReproduceConfig(quick=True))
    intro = rep.parts[0]
    assert "Optimization and experimental verification of a variable ratio flow divider " \
           "valve" in intro
    assert "T. Wiens, R. Burton, G. Schoenau, J. Ruan" in intro


def test_provenance_reads_installed_distributions():
    # issue 13 item 6: SALib 1.6 has no __version__, so the report said "not installed"
    # although it imports; now "not installed" only for what cannot be found at all
    import importlib.util

    import matplotlib
    import numpy
    import scipy

    from flowdivider.report.provenance import PACKAGES, package_version, versions

    v = versions()
    for name in PACKAGES:
        importable = importlib.util.find_spec(name) is not None
        assert (v[name] != "not installed") is importable, (name, v[name])
    # the modules that do define __version__ agree with what the report prints
    for mod in (numpy, scipy, matplotlib):
        assert v[mod.__name__] == mod.__version__
    assert package_version("no-such-distribution-flowdivider-test") == "not installed"
