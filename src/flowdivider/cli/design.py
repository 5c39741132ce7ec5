"""``flowdivider design``: the template of an own valve design, and the resolved design.

::

    flowdivider design template [--design FILE] [--set NAME=VALUE ...] [--out FILE [--force]]
    flowdivider design show [--design FILE] [--set NAME=VALUE ...] [--json]

``template`` writes :meth:`flowdivider.design.ValveDesign.template_toml`: a TOML file of
every parameter (SI), each key with its meaning, unit, default, accepted range, group
and source as comments, grouped by the metadata ``group``; it loads back unchanged
(``ValveDesign.from_toml``).  By default it is the paper's Table 3 design; ``--design``
and ``--set`` template another.  Without ``--out`` the text goes to stdout; ``--out``
refuses an existing file unless ``--force`` and a directory (exit 2).  JSON: ``template``
(the text) or ``out`` (the path written), and ``parameters`` (how many).

``show`` prints the design after ``--design`` and ``--set`` as a table (name, SI value,
unit, engineering units, group, description; ``*`` marks a value that differs from the
paper design).  JSON keys: ``design`` (name -> SI value), ``units`` (name -> SI unit),
``changed`` (names that differ from the paper design) and ``source``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from flowdivider.cli._common import ParameterError, add_design_args, load_design, table
from flowdivider.design import ValveDesign


def register(sub: argparse._SubParsersAction, parents: list[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "design", help="template of an own valve design (TOML); the resolved design",
        description="Write a commented TOML template of every design parameter, or show "
                    "a design after its file and --set overrides. Values are SI.")
    dsub = p.add_subparsers(dest="design_command", metavar="SUBCOMMAND", required=True)
    t = dsub.add_parser(
        "template", parents=parents,
        help="a commented TOML of every parameter (unit, meaning, default, range, source)",
        description="Write a TOML design file with every parameter of the valve (SI), "
                    "each commented with its meaning, unit, default, accepted range, "
                    "group and source. It loads back unchanged with --design FILE.")
    add_design_args(t)
    t.add_argument("--out", metavar="FILE",
                   help="write the template to FILE (default: stdout)")
    t.add_argument("--force", action="store_true", help="replace an existing --out file")
    t.set_defaults(func=run, path_kinds={"out": "file"})
    s = dsub.add_parser(
        "show", parents=parents, help="the resolved design: name, value, unit, meaning",
        description="Print a design after its --design file and --set overrides: every "
                    "parameter with its SI value and unit, engineering units beside, and "
                    "its meaning. --json gives 'design' (name -> SI value).")
    add_design_args(s)
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> tuple[dict, str]:
    design = load_design(args)
    if args.design_command == "template":
        return _template(args, design)
    return _show(args, design)


def _source(args: argparse.Namespace) -> str:
    src = f"design file {args.design}" if args.design else "paper Table 3 design"
    if args.set:
        src += " with " + ", ".join(args.set)
    return src


def _template(args: argparse.Namespace, design: ValveDesign) -> tuple[dict, str]:
    text = design.template_toml()
    n = len(ValveDesign.names())
    if args.out is None:
        return {"template": text, "parameters": n}, text
    path = Path(args.out)
    if path.exists() and not args.force:  # a directory is refused by check_paths
        raise ParameterError(f"--out {str(path)!r} exists; give --force to replace it")
    _write_atomic(path, text)
    return ({"out": str(path), "parameters": n},
            f"wrote {path} ({n} parameters of the {_source(args)}, SI units); edit it, "
            f"then: flowdivider design show --design {path}")


def _write_atomic(path: Path, text: str) -> None:
    """:func:`flowdivider.files.write_text`, its OS error as the ``--out`` error line."""
    from flowdivider.files import write_text

    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        write_text(path, text)
    except OSError as e:
        raise ParameterError(f"--out {str(path)!r} cannot be written ({e.strerror})") from None


def engineering(value: float, unit: str) -> str:
    """``value`` [SI ``unit``] in the unit a valve engineer reads, or "" if SI is it."""
    from flowdivider.units import engineering_unit

    conv = engineering_unit(value, unit, volume="cm^3")
    return f"{value / conv[0]:.4g} {conv[1]}" if conv else ""


def _show(args: argparse.Namespace, design: ValveDesign) -> tuple[dict, str]:
    values = design.to_dict()
    info = ValveDesign.field_info()
    default = ValveDesign.paper_optimum().to_dict()
    changed = [k for k, v in values.items() if v != default[k]]
    rows = []
    for name, v in values.items():
        m = info[name]
        rows.append((name, f"{v:.6g}" + (" *" if name in changed else ""), m["unit"],
                     engineering(v, m["unit"]), m["group"], m["description"]))
    src = _source(args)
    head = (f"Design: {src} ({len(values)} parameters, SI; "
            + (f"* = differs from the paper design: {', '.join(changed)})" if changed
               else "all equal to the paper design)"))
    text = head + "\n" + table(rows, ("name", "value", "unit", "also", "group",
                                      "description"))
    result = {"design": values, "units": {k: info[k]["unit"] for k in values},
              "changed": changed, "source": src}
    return result, text
