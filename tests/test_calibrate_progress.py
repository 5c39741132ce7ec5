"""The calibration's progress (issue 13): one updating line on a terminal, sparse lines
elsewhere, instead of one line per residual evaluation (about 30 a second).

A fake clock makes the throttling exact: with ``interval`` s between lines, ``n``
evaluations spread over ``T`` seconds give the first line, at most ``T / interval``
more and the final one.
"""

from __future__ import annotations

import io

from flowdivider.studies.calibrate import ProgressLine, calibrate


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_not_a_terminal_gives_sparse_lines():
    lines: list[str] = []
    clock = FakeClock()
    p = ProgressLine(lines.append, io.StringIO(), interval=10.0, clock=clock)
    for k in range(240):  # 240 evaluations over 30 s, 8 a second (times exact in binary)
        clock.now = 0.125 * k
        p.update(float(240 - k))
    p.close()
    # the first at t = 0, then at 10 and 20 s (29.875 s is < 10 s after 20), the final
    assert len(lines) == 4, lines
    assert lines[0].startswith("calibration: 1 evaluation")
    assert lines[-1] == "calibration: 240 evaluations, best cost 1, 30 s, done"


def test_a_terminal_gets_one_carriage_return_line():
    lines: list[str] = []
    clock = FakeClock()
    term = Terminal()
    p = ProgressLine(lines.append, term, tty_interval=0.125, clock=clock)
    p.set_stage("grid of 30 points")
    for k in range(30):
        clock.now = 0.0625 * k  # 16 a second: every other one redraws
        p.update(None if k == 3 else 10.0 - 0.1 * k)
    live = term.getvalue()
    assert "\n" not in live  # never a new line on the terminal
    assert live.count("\r") == 15  # one redraw every 0.125 s over 1.8 s
    assert "(grid of 30 points)" in live and "1 failed" in live
    assert lines == []  # the sink hears nothing until the end
    p.close()
    assert term.getvalue().endswith("\r")  # the live line is cleared ...
    assert lines == ["calibration: 30 evaluations, 1 failed, best cost 7.1, 2 s, done"]


def test_an_interrupted_fit_prints_no_done_line():
    lines: list[str] = []
    p = ProgressLine(lines.append, Terminal(), clock=FakeClock())
    p.update(1.0)
    p.close(done=False)
    assert lines == []


def test_calibrate_reports_a_few_lines_and_its_evaluations(capsys):
    # a one-point grid and a short search: the final line counts every evaluation
    lines: list[str] = []
    cal = calibrate(grid={"friction_scale": (1.0,), "pilot_fraction": (0.5,)},
                    max_nfev=3, n_starts=1, progress=lines.append)
    assert 1 <= len(lines) <= 3, lines  # not one per evaluation
    assert lines[-1].startswith(f"calibration: {cal.nfev} evaluations")
    assert lines[-1].endswith(", done")
    assert capsys.readouterr().err == ""  # stderr under pytest is no terminal
