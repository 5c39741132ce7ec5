"""Paths checked before any work (issue 12, item 4): ``--out``, ``--plot``, input files.

The contract (design/interface.md): an output that cannot be written, or an input that
is not a regular UTF-8 file within the size cap, is bad input: exit status 2 and one
``error:`` line naming the option and the path, never a traceback, never a hang.  The
check happens right after parsing (``cli._common.check_paths``, called by ``cli.main``):
each test replaces the command's ``run`` by one that fails, so an exit 2 here proves the
command did no work.  Tests run as root, for whom a read-only directory is still
writable: unwritability is tested with a path under a regular file, and the chmod case
is skipped for root.
"""

from __future__ import annotations

import importlib
import os

import numpy as np
import pytest

from flowdivider.cli.main import main
from flowdivider.errors import InputFileError, ParameterError
from flowdivider.files import (
    MAX_INPUT_ENV,
    check_input_file,
    check_output_dir,
    check_output_file,
    max_input_bytes,
    read_text,
)

OUT_COMMANDS = {
    "simulate": ["simulate"],
    "stability": ["stability"],
    "sensitivity": ["sensitivity"],
    "reproduce": ["reproduce", "--quick"],
}


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def one_error(err, *needles):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error:"), err
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


@pytest.fixture
def no_work(monkeypatch):
    """Replace a command's ``run``: reaching it means the path was not checked first."""

    def forbid(name):
        def run(args):  # pragma: no cover - reached only on failure
            raise AssertionError(f"{name} started work before checking its paths")
        monkeypatch.setattr(importlib.import_module(f"flowdivider.cli.{name}"), "run", run)

    return forbid


def a_file(tmp_path):
    p = tmp_path / "a_file.txt"
    p.write_text("not a directory\n")
    return p


def recording(path):
    t = np.linspace(0.0, 1.0, 201)
    q1 = np.where(t >= 0.4, 2.6e-4, 2.5e-4)
    np.savetxt(path, np.column_stack([t, q1, 5e-4 - q1]), delimiter=",",
               header="t,QL1,QL2", comments="", fmt="%.17g")
    return str(path)


# ------------------------------------------------------------------ --out, every command
@pytest.mark.parametrize("cmd", sorted(OUT_COMMANDS))
def test_out_existing_file_exit_2(tmp_path, capsys, no_work, cmd):
    # old behaviour: FileExistsError traceback from mkdir, after the simulation ran
    no_work(cmd)
    f = a_file(tmp_path)
    rc, out, err = run(capsys, *OUT_COMMANDS[cmd], "--out", str(f))
    assert rc == 2 and out == ""
    one_error(err, "--out", str(f), "existing file", "not a directory")


@pytest.mark.parametrize("cmd", sorted(OUT_COMMANDS))
def test_out_device_exit_2(capsys, no_work, cmd):
    # old behaviour: FileExistsError (or NotADirectoryError) traceback for /dev/null
    no_work(cmd)
    rc, _, err = run(capsys, *OUT_COMMANDS[cmd], "--out", os.devnull)
    assert rc == 2
    one_error(err, "--out", os.devnull, "a device")


@pytest.mark.parametrize("cmd", sorted(OUT_COMMANDS))
def test_out_under_a_file_exit_2(tmp_path, capsys, no_work, cmd):
    # an unwritable place even for root: a directory below a regular file
    no_work(cmd)
    target = a_file(tmp_path) / "sub"
    rc, _, err = run(capsys, *OUT_COMMANDS[cmd], "--out", str(target))
    assert rc == 2
    one_error(err, "--out", str(target), "cannot be created", "not a directory")


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0,
                    reason="root writes into a read-only directory")
@pytest.mark.parametrize("cmd", sorted(OUT_COMMANDS))
def test_out_read_only_dir_exit_2(tmp_path, capsys, no_work, cmd):
    no_work(cmd)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        rc, _, err = run(capsys, *OUT_COMMANDS[cmd], "--out", str(ro / "new"))
        assert rc == 2
        one_error(err, "--out", "not writable")
    finally:
        ro.chmod(0o700)


def test_optimize_out_checked_too(tmp_path, capsys, no_work):
    # optimize used to refuse these inside its run log; now before any work, same rule
    no_work("optimize")
    rc, _, err = run(capsys, "optimize", "--out", os.devnull)
    assert rc == 2
    one_error(err, "--out", os.devnull)


def test_out_new_and_existing_directories_accepted(tmp_path):
    assert check_output_dir(tmp_path) == tmp_path
    assert check_output_dir(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert not (tmp_path / "a").exists()  # the check creates nothing


# ------------------------------------------------------------------ metrics --plot
def test_plot_under_a_file_exit_2(tmp_path, capsys):
    # old behaviour: NotADirectoryError/FileExistsError traceback from savefig's mkdir
    csv = recording(tmp_path / "r.csv")
    target = a_file(tmp_path) / "fig.png"
    rc, _, err = run(capsys, "metrics", csv, "--step-time", "0.4", "--plot", str(target))
    assert rc == 2
    one_error(err, "--plot", str(target), "cannot be created")


def test_plot_device_or_directory_exit_2(tmp_path, capsys, no_work):
    no_work("metrics")
    csv = recording(tmp_path / "r.csv")
    rc, _, err = run(capsys, "metrics", csv, "--step-time", "0.4", "--plot", os.devnull)
    assert rc == 2
    one_error(err, "--plot", os.devnull)  # no .png/.svg suffix: refused before anything
    d = tmp_path / "d.png"
    d.mkdir()
    rc, _, err = run(capsys, "metrics", csv, "--step-time", "0.4", "--plot", str(d))
    assert rc == 2
    one_error(err, "--plot", str(d), "is a directory")


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0,
                    reason="root writes into a read-only directory")
def test_plot_read_only_dir_exit_2(tmp_path, capsys, no_work):
    no_work("metrics")
    csv = recording(tmp_path / "r.csv")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        rc, _, err = run(capsys, "metrics", csv, "--step-time", "0.4", "--plot",
                         str(ro / "f.png"))
        assert rc == 2
        one_error(err, "--plot", "not writable")
    finally:
        ro.chmod(0o700)


def test_output_file_rules():
    with pytest.raises(ParameterError, match="is a device"):
        check_output_file(os.devnull, "--plot")
    with pytest.raises(ParameterError, match=r"must end in \.png or \.svg"):
        check_output_file("fig.pdf", "--plot", suffixes=(".png", ".svg"))


# ------------------------------------------------------------------ input files
@pytest.mark.timeout(60)
def test_metrics_dev_zero_refused_unread(capsys):
    # old behaviour: read_text of /dev/zero until MemoryError
    rc, _, err = run(capsys, "metrics", "/dev/zero", "--step-time", "0.4")
    assert rc == 2
    one_error(err, "/dev/zero", "device", "regular file")


@pytest.mark.timeout(60)
@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_metrics_fifo_refused_without_hang(tmp_path, capsys):
    # old behaviour: open() of a FIFO with no writer blocks forever (the timeout here
    # is the fake slow peer: nobody ever writes)
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    rc, _, err = run(capsys, "metrics", str(fifo), "--step-time", "0.4")
    assert rc == 2
    one_error(err, str(fifo), "FIFO")


@pytest.mark.timeout(60)
@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_design_fifo_and_device_refused(tmp_path, capsys, no_work):
    no_work("size")
    fifo = tmp_path / "design.toml"
    os.mkfifo(fifo)
    for path in (str(fifo), "/dev/zero"):
        rc, _, err = run(capsys, "size", "--design", path)
        assert rc == 2
        one_error(err, "--design", path, "regular file")


def test_size_cap_documented_and_overridable(tmp_path, capsys, monkeypatch):
    csv = recording(tmp_path / "r.csv")
    size = os.path.getsize(csv)
    monkeypatch.setenv(MAX_INPUT_ENV, str(size - 1))
    rc, _, err = run(capsys, "metrics", csv, "--step-time", "0.4")
    assert rc == 2
    one_error(err, csv, f"above the limit of {size - 1} bytes", MAX_INPUT_ENV)
    monkeypatch.setenv(MAX_INPUT_ENV, "1k")
    assert max_input_bytes() == 1024
    monkeypatch.setenv(MAX_INPUT_ENV, str(size))
    rc, _, _ = run(capsys, "metrics", csv, "--step-time", "0.4")
    assert rc == 0
    toml = tmp_path / "d.toml"
    toml.write_text("r = 0.0133\n" + "#" * 2000 + "\n")
    monkeypatch.setenv(MAX_INPUT_ENV, "100")
    rc, _, err = run(capsys, "size", "--design", str(toml))
    assert rc == 2
    one_error(err, "--design", "above the limit of 100 bytes")


def test_size_cap_env_value_checked(monkeypatch):
    monkeypatch.delenv(MAX_INPUT_ENV, raising=False)
    assert max_input_bytes() == 64 * 1024 * 1024
    monkeypatch.setenv(MAX_INPUT_ENV, "lots")
    with pytest.raises(ParameterError, match=MAX_INPUT_ENV):
        max_input_bytes()


def test_metrics_latin1_byte_names_file_and_line(tmp_path, capsys):
    p = tmp_path / "latin1.csv"
    p.write_bytes(b"t,QL1,QL2\n# Messung M\xfcller\n0,1,1\n0.5,1,1\n1,1,1\n")
    rc, _, err = run(capsys, "metrics", str(p), "--step-time", "0.4")
    assert rc == 2
    one_error(err, str(p), "0xfc", "line 2", "not UTF-8")


def test_metrics_binary_content_names_file(tmp_path, capsys):
    p = tmp_path / "binary.csv"
    p.write_bytes(b"t,QL1,QL2\n\x00\x01\x02\x89PNG\r\n")
    rc, _, err = run(capsys, "metrics", str(p), "--step-time", "0.4")
    assert rc == 2
    one_error(err, str(p), "binary")


def test_read_text_rules(tmp_path):
    p = tmp_path / "ok.toml"
    p.write_bytes("\ufeffr = 0.0133 # \u00b5m\n".encode())
    assert read_text(p).startswith("r = 0.0133")  # BOM dropped, UTF-8 decoded
    with pytest.raises(InputFileError, match="file not found"):
        check_input_file(tmp_path / "missing.toml", "--design")
    with pytest.raises(InputFileError, match="is a directory"):
        check_input_file(tmp_path, "--design")
