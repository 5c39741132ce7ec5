"""The report loads in a real browser (Debian's headless ``chromium``, installed by
.ci/run) with every figure and no script or console error.

The page records image failures, errors and its own width in ``#report-status`` at
``load`` (see ``report/html.py``); ``--dump-dom`` prints the DOM after the load event.
A page wider than the browser window has something running past its edge (issue 13:
the House of Quality as a long ``<pre>``); every table scrolls inside its own box.

In the default run a small report (three figures, built in well under a second with
:class:`flowdivider.report.html.Report`) is checked, together with pages that are broken
on purpose, so the check is shown to catch a broken image and a script error.  The
README's main job, ``flowdivider reproduce --quick`` (minutes), is checked the same way
under ``-m slow``.  Without chromium the browser tests are skipped, saying why.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from flowdivider.report.html import Report

BROWSERS = ("chromium", "chromium-browser", "google-chrome")
BROWSER = next((p for p in map(shutil.which, BROWSERS) if p), None)
needs_browser = pytest.mark.skipif(
    BROWSER is None, reason="headless chromium not found on PATH (apt-get install chromium; "
                            ".ci/run installs it)")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
#: browser window [px]: narrower than the page's 1100 px text column, a laptop's width
WINDOW = (1000, 800)


def load_in_browser(html) -> dict[str, str]:
    """The ``data-*`` attributes of ``#report-status`` after chromium loaded ``html``."""
    dom = subprocess.run([BROWSER, "--headless", "--no-sandbox", "--disable-gpu",
                          f"--window-size={WINDOW[0]},{WINDOW[1]}",
                          "--virtual-time-budget=10000", "--dump-dom", html.as_uri()],
                         capture_output=True, text=True, timeout=180).stdout
    status = re.search(r'<div id="report-status"([^>]*)>', dom)
    assert status, "report status element missing from the rendered DOM"
    return dict(re.findall(r'data-([a-z-]+)="([^"]*)"', status.group(1)))


def assert_loads_cleanly(html, min_figures: int) -> None:
    attrs = load_in_browser(html)
    assert attrs["loaded"] == "yes"
    n_fig = len(re.findall(r"<figure>", html.read_text()))
    assert int(attrs["images"]) == n_fig >= min_figures
    assert attrs["broken"] == "0"
    assert attrs["errors"] == "0", attrs.get("error-text")
    # nothing runs past the page edge: the document is no wider than the window
    assert int(attrs["page-width"]) <= int(attrs["view-width"]) <= WINDOW[0], attrs


def _small_report(tmp_path) -> Report:
    """A report with a table, a PNG and an SVG line plot and the Fig. 6 picture."""
    from flowdivider.analysis.metrics import step_metrics
    from flowdivider.plots.figure import new_figure, save_figure
    from flowdivider.plots.metrics_plots import plot_error_shading

    rep = Report("fixture report")
    rep.h2("1. Figures", "figures")
    rep.p("Three small figures and a table, as the reproduction report writes them.")
    x = np.linspace(0.0, 1.0, 50)
    for name in ("line.png", "line.svg"):
        fig, ax = new_figure(1, 1, (3.0, 2.0))
        ax[0, 0].plot(x, x**2)
        rep.figure(save_figure(fig, tmp_path / "figures" / name), f"a line ({name})")
    # a synthetic step response (Qs = 1e-3 m^3/s, decaying 5 % disturbance after 0.4 s)
    t = np.linspace(0.0, 1.0, 1001)
    d = np.where(t >= 0.4, 5e-5 * np.exp(-(t - 0.4) / 0.02), 0.0)
    q1 = 5e-4 + d
    m = step_metrics(t, q1, 1e-3 - q1, 0.4)
    rep.figure(plot_error_shading(t, q1, 1e-3 - q1, m, tmp_path / "figures" / "fig6.png"),
               "error areas (Fig. 6)")
    rep.table(["metric", "value"], [["%E_ss", f"{m.ess_percent:.3g} %"]], classes=["", "sim"])
    # a table far wider than the window (40 columns of 12 digits): it must scroll in its
    # own box, not widen the page
    rep.table([f"column {j}" for j in range(40)], [[f"{j:012d}" for j in range(40)]])
    return rep


@pytest.fixture()
def small_report(tmp_path):
    rep = _small_report(tmp_path)
    return rep, rep.write(tmp_path / "report.html")


def test_small_report_is_self_contained(small_report):
    # no network and no sibling files needed: every image is a data URI
    rep, html = small_report
    text = html.read_text()
    assert rep.n_figures == 3 and text.count("<figure>") == 3
    assert text.count('src="data:image/png;base64,') == 2
    assert text.count('src="data:image/svg+xml;base64,') == 1
    assert 'id="report-status" data-loaded="no"' in text
    assert "Figure 3. error areas (Fig. 6)" in text


@pytest.mark.browser
@needs_browser
def test_small_report_loads_in_headless_chromium(small_report):
    _, html = small_report
    assert_loads_cleanly(html, min_figures=3)


@pytest.mark.browser
@needs_browser
def test_browser_check_catches_a_broken_image_a_script_error_and_an_overflow(tmp_path):
    # the same check on pages broken on purpose: it must report them, or a clean result
    # above would prove nothing
    bad_png = tmp_path / "bad.png"
    bad_png.write_bytes(PNG_MAGIC + b"not an image")
    rep = Report("broken on purpose")
    rep.figure(bad_png, "a PNG header and nothing else")
    rep.raw("<script>throw new Error('boom from the fixture');</script>")
    rep.raw('<table style="width:3000px"><tr><td>unboxed</td></tr></table>')
    attrs = load_in_browser(rep.write(tmp_path / "broken.html"))
    assert attrs["loaded"] == "yes"
    assert attrs["images"] == "1" and attrs["broken"] == "1"
    assert int(attrs["errors"]) >= 1 and "boom from the fixture" in attrs["error-text"]
    # a table outside a scroll box runs past the edge, and the width check sees it
    assert int(attrs["page-width"]) > int(attrs["view-width"])


# ---------------------------------------------------------------------------------------
# the full `reproduce --quick` (minutes): -m slow
# ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    proc = subprocess.run([sys.executable, "-m", "flowdivider", "reproduce", "--quick",
                           "--out", str(out), "--json"], capture_output=True, text=True,
                          timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, proc


@pytest.mark.slow
@pytest.mark.browser
@needs_browser
def test_reproduce_quick_loads_in_headless_chromium(quick_report):
    out, _ = quick_report
    assert_loads_cleanly(out / "report.html", min_figures=12)


@pytest.mark.slow
def test_reproduce_quick_json_keys_files_and_provenance(quick_report):
    out, proc = quick_report
    d = json.loads(proc.stdout)
    for key in ("table4", "table5", "report"):
        assert key in d
    for row in d["table4"]:
        assert {"dp_fixed", "paper", "simulated"} <= set(row)
        assert {"ess_percent", "ecudy"} <= set(row["paper"]) & set(row["simulated"])
    for row in d["table5"]:
        assert {"dp_l", "paper", "simulated"} <= set(row)
    # reproduce.json holds the same result as the command's JSON
    saved = json.loads((out / "reproduce.json").read_text())
    assert saved["table4"] == d["table4"] and saved["trends"] == d["trends"]
    for name in ("ratio_curve", "standard_test", "error_areas", "eigenvalues", "hoq",
                 "convergence", "pareto", "rig_fig9", "rig_fig13", "sync_A", "sync_C",
                 "tolerance"):
        assert (out / "figures" / f"{name}.png").read_bytes()[:8] == PNG_MAGIC, name
    text = (out / "report.html").read_text()
    for needle in ("numbers from the paper", "assumed", "Provenance", "numpy"):
        assert needle in text
