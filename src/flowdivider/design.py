"""The valve design: every parameter by name, with unit, default, range and source.

``ValveDesign`` is a frozen dataclass; ``dataclasses.replace(design, r=0.012)`` makes a
variant.  The same field names are used by ``--set NAME=VALUE`` on the command line
and in design TOML files (flat ``name = value`` pairs, optionally under ``[design]``).

The metadata of each field (``unit``, ``description``, ``source``, ``bounds``) is the
single place that documents a parameter: ``docs/model.md``'s parameter table is
generated from it (``python -m flowdivider.design``), so the two cannot drift.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flowdivider.errors import InputFileError, ParameterError
from flowdivider.units import METADATA_DIMENSIONS, has_unit, parse_quantity
from flowdivider.validate import FLOW_HINTS, PRESSURE_HINTS, in_range, plausible, real


def _p(default: float, unit: str, description: str, source: str, low: float, high: float,
       *, low_open: bool = True, high_open: bool = False, group: str = "assumed") -> Any:
    return field(
        default=default,
        metadata={
            "unit": unit,
            "description": description,
            "source": source,
            "bounds": (low, high),
            "low_open": low_open,
            "high_open": high_open,
            "group": group,
        },
    )


INF = math.inf
#: largest radial clearance as a fraction of the spool radius: the narrow-annulus
#: leakage (Merritt 1967 Eq. 4-11) and film-shear laws hold for delta << r (their error
#: is of order delta/r, 1 % at this limit)
DELTA_MAX_FRAC = 0.01
T3 = "paper Table 3 (optimised)"
FIXED = "paper Sec. 4: fixed for the optimisation (manufacturer's estimate)"


@functools.cache
def _field_checks(cls: type) -> tuple[tuple[str, float, float, bool, bool, str], ...]:
    """Each field's ``(name, low, high, low_open, high_open, unit)`` of the
    :class:`ValveDesign` class ``cls`` (a subclass's own fields included)."""
    out = []
    for f in dataclasses.fields(cls):
        md = f.metadata
        lo, hi = md["bounds"]
        out.append((f.name, lo, hi, md["low_open"], md["high_open"],
                    "" if md["unit"] == "-" else md["unit"]))
    return tuple(out)


@functools.cache
def _field_names(cls: type) -> frozenset[str]:
    """The field names of the :class:`ValveDesign` class ``cls`` (for the check of
    :meth:`ValveDesign.with_values`, which an optimiser calls for every candidate)."""
    return frozenset(f.name for f in dataclasses.fields(cls))


@dataclass(frozen=True)
class ValveDesign:
    """A variable-ratio 2D flow divider valve (Wiens et al.), all SI.

    Groups: ``optimised`` (the paper's Table 3), ``fixed`` (set by the paper),
    ``fluid``, ``operating`` (the nominal point the targets refer to) and ``assumed``
    (not given by the paper; defaults from the design reconstruction, see
    ``docs/model.md``).
    """

    # --- the paper's optimised parameters (Table 3) --------------------------------
    r: float = _p(13.3e-3, "m", "spool radius", T3, 0.0, 0.1, group="optimised")
    b: float = _p(1.35e-3, "m", "width of the pilot (bridge) groove", T3, 0.0, 0.02,
                  group="optimised")
    dPt: float = _p(7.91e6, "Pa", "total pressure drop across the valve at the nominal point",
                    T3, 0.0, 1e8, group="optimised")
    PoPt: float = _p(0.886, "-", "fixed-orifice drop over total drop, P_o/P_t", T3, 0.0, 1.0,
                     high_open=True, group="optimised")
    Fo: float = _p(0.421, "-", "fractional opening of the variable orifices, spool centred",
                   T3, 0.0, 1.0, group="optimised")
    # --- fixed by the paper ----------------------------------------------------------
    delta: float = _p(3e-6, "m", "radial clearance between spool and casing", FIXED, 0.0, 1e-3,
                      group="fixed")
    trim: float = _p(0.8e-3, "m", "orifice rim thickness (sealing length of the rim)", FIXED,
                     0.0, 0.05, group="fixed")
    # --- fluid -------------------------------------------------------------------------
    rho: float = _p(870.0, "kg/m^3", "oil density", "mineral oil (ISO VG 32)", 0.0, 2000.0,
                    group="fluid")
    mu: float = _p(0.03, "Pa s", "dynamic viscosity", "ISO VG 32 near 40 degC (assumed)",
                   0.0, 10.0, group="fluid")
    beta: float = _p(1.0e9, "Pa", "effective bulk modulus",
                     "Merritt sec. 2.3: 1.4-1.7 GPa pure oil, lowered by air and hoses",
                     0.0, 1e11, group="fluid")
    # --- nominal operating point (the design targets refer to it) -----------------------
    Qs_nom: float = _p(1.0e-3, "m^3/s", "nominal source flow (60 L/min)",
                       "paper Sec. 4 standard test", 0.0, 1.0, group="operating")
    PL_nom: float = _p(10.0e6, "Pa", "nominal load pressure, both branches",
                       "paper Sec. 4 standard test", 0.0, 1e8, group="operating")
    # --- orifice and force coefficients --------------------------------------------------
    Cd: float = _p(0.61, "-", "discharge coefficient of every orifice", "Merritt 1967 sec. 3.2",
                   0.0, 1.0)
    Cv: float = _p(0.98, "-", "velocity coefficient of the jet", "Merritt 1967 sec. 5.4",
                   0.0, 1.0)
    jet_angle: float = _p(69.0 * math.pi / 180.0, "rad", "jet angle of the metering orifices",
                          "Merritt 1967 sec. 5.4 (69 deg)", 0.0, math.pi / 2, high_open=True)
    p_cr: float = _p(1.0e3, "Pa", "laminar-turbulent transition pressure of the orifice law",
                     "assumed (smoothing; design reconstruction)", 0.0, 1e6)
    # --- pilot stage (hydraulic bridges) --------------------------------------------------
    phi0: float = _p(math.pi, "rad", "angular length of the bridge groove (maximum angle)",
                     "assumed", 0.0, 2 * math.pi)
    h_g: float = _p(0.25e-3, "m", "depth of the bridge groove (must be << b)", "assumed",
                    0.0, 0.01)
    R_min_frac: float = _p(1e-3, "-", "end resistance of a bridge, fraction of the groove's",
                           "assumed (keeps the bridge finite at phi = 0, phi0)", 0.0, 1.0,
                           low_open=False)
    R_pilot: float = _p(0.0, "Pa s/m^3", "resistance of the pilot line from P_s to each bridge",
                        "assumed; 0 in the valve, > 0 for the test rig (paper Sec. 5)",
                        0.0, INF, low_open=False, high_open=True)
    # --- metering notches --------------------------------------------------------------
    n_notch: float = _p(4.0, "-", "number of semicircular notches per metering land",
                        "assumed", 0.0, 64.0)
    A_leak: float = _p(1e-9, "m^2", "residual area of a closed metering orifice",
                       "assumed (lap clearance)", 0.0, 1e-5, low_open=False)
    Fo_mode: float = _p(0.0, "-", "reading of Fo: 0 = fraction of notch opening, "
                        "1 = fraction of notch area", "assumed (paper ambiguous)", 0.0, 1.0,
                        low_open=False)
    # --- leakage -----------------------------------------------------------------------
    L_pilot: float = _p(5e-3, "m", "sealing length of a pilot land (b_i -> a_i)", "assumed",
                        0.0, 0.1)
    L_centre: float = _p(10e-3, "m", "sealing length of the centre land (L1 <-> L2)", "assumed",
                         0.0, 0.1)
    ecc: float = _p(0.0, "-", "eccentricity ratio of the spool in its bore", "assumed concentric",
                    0.0, 1.0, low_open=False)
    # --- spool mechanics ------------------------------------------------------------------
    mass: float = _p(0.35, "kg", "spool mass", "steel, 26.6 mm dia, ~80 mm long (assumed)",
                     0.0, 100.0)
    L_lands: float = _p(0.04, "m", "total land length in shear (viscous damping)", "assumed",
                        0.0, 1.0)
    F_c: float = _p(4.0, "N", "Coulomb (sliding) friction force of the spool lands",
                    "assumed; with the two glands' 2 x 2 N the 8 N total of 0.1; = F_s: no "
                    "Stribeck decay by default (docs/model.md 2.6)", 0.0, 1e4, low_open=False)
    F_s: float = _p(4.0, "N", "static (breakaway) friction force of the spool lands, >= F_c",
                    "assumed (see F_c)", 0.0, 1e4, low_open=False)
    v_s: float = _p(1e-3, "m/s", "Stribeck velocity", "assumed", 0.0, 10.0)
    sigma0: float = _p(4.0e6, "N/m", "LuGre presliding (bristle) stiffness",
                       "assumed: F_s/sigma0 = 2 um presliding displacement (Armstrong-"
                       "Helouvry et al. 1994: 1-10 um for lubricated metal contacts)",
                       0.0, 1e12)
    sigma1: float = _p(2.4e3, "N s/m", "LuGre bristle damping",
                       "assumed: 2 sqrt(sigma0 mass), critical damping of the presliding "
                       "mode (Canudas de Wit et al. 1995)", 0.0, 1e9, low_open=False)
    v_eps: float = _p(1e-9, "m/s", "smoothing of |v| in the LuGre bristle equation",
                      "numerical; results change < 1 % on tenfold refinement, 6 % at "
                      "1e-7 (docs/model.md 2.6)", 0.0, 1e-8)
    d_shaft: float = _p(6e-3, "m", "diameter of the rotation shaft through the end cap(s)",
                        "assumed (Fig. 3, seal glands 3; stepper-motor drive, Sec. 2)", 0.0,
                        0.05, low_open=False)
    shaft_ends: float = _p(2.0, "-", "spool ends the shaft passes through: 0, 1 (b1 end) "
                           "or 2 (both, area balanced)",
                           "assumed: Fig. 3 shows seal glands (plural) at both ends",
                           0.0, 2.0, low_open=False)
    F_seal: float = _p(2.0, "N", "friction of one shaft seal gland (added to F_c and F_s)",
                       "assumed: low-friction PTFE rotary seal on a 6 mm shaft", 0.0, 1e4,
                       low_open=False)
    K_groove: float = _p(1.5, "-", "entrance loss coefficient of a bridge groove (from P_s)",
                         "Idelchik 1994 diagram 3-1: sharp entrance 0.5, plus 1 for the "
                         "kinetic head", 0.0, 10.0, low_open=False)
    x_stop: float = _p(1.5e-3, "m", "stroke limit of the spool, each side", "assumed", 0.0, 0.05)
    k_stop: float = _p(1e8, "N/m", "end-stop contact stiffness", "assumed", 0.0, 1e12)
    c_stop: float = _p(5.0e3, "N s/m", "end-stop contact damping", "assumed", 0.0, 1e9,
                       low_open=False)
    # --- volumes -------------------------------------------------------------------------
    V_s: float = _p(2e-5, "m^3", "source (inlet) volume", "assumed", 0.0, 1.0)
    V_a: float = _p(2e-6, "m^3", "intermediate chamber volume, each branch", "assumed", 0.0, 1.0)
    V_L: float = _p(2e-5, "m^3", "load line volume, each branch", "assumed", 0.0, 1.0)
    V_b0: float = _p(2e-6, "m^3", "spool end chamber volume at x = 0", "assumed", 0.0, 1.0)

    # --- manufacturing deviations (0 = the nominal, symmetric valve) ------------------
    dA_o: float = _p(0.0, "-", "fixed-orifice mismatch (A_o1 - A_o2)/A_o: A_o1 = A_o (1 + dA_o/2),"
                     " A_o2 = A_o (1 - dA_o/2)", "tolerance (nominal 0)", -0.5, 0.5,
                     low_open=False, group="tolerance")
    dphi_2: float = _p(0.0, "rad", "angular offset of bridge 2's sensing channel from its "
                       "nominal position (moves bridge 2's tap by dphi_2/phi0)",
                       "tolerance (nominal 0)", -0.5, 0.5, low_open=False, group="tolerance")
    ddelta_1: float = _p(0.0, "m", "deviation of the side-1 lands' radial clearance from delta",
                         "tolerance (nominal 0)", -1e-3, 1e-3, low_open=False,
                         group="tolerance")
    ddelta_2: float = _p(0.0, "m", "deviation of the side-2 lands' radial clearance from delta",
                         "tolerance (nominal 0)", -1e-3, 1e-3, low_open=False,
                         group="tolerance")

    def __post_init__(self) -> None:
        # runs on construction and on dataclasses.replace
        self._check_fields(_field_checks(type(self)))
        self._check_relations()

    def _check_fields(self, checks) -> None:
        # every field must be a real number (a string, bool or None is refused, not
        # converted) and is stored as float.  A finite float inside its bounds passes as
        # it is (an optimiser builds thousands of designs: the full checks cost 0.25 ms a
        # design); anything else goes through the full checks, which convert it or name
        # the field and its range.
        for name, lo, hi, low_open, high_open, unit in checks:
            v = getattr(self, name)
            if type(v) is float and math.isfinite(v) and (lo < v if low_open else lo <= v) \
                    and (v < hi if high_open else v <= hi):
                continue
            v = real(name, v)
            object.__setattr__(self, name, v)
            in_range(name, v, lo, hi, low_open=low_open, high_open=high_open, unit=unit)

    def _check_relations(self) -> None:
        # the nominal operating point: plausible ranges as for a scenario's inputs
        # (flowdivider.scenarios.scenario.PLAUSIBLE), with a hint at a unit typed as SI
        plausible("Qs_nom", self.Qs_nom, 1e-6, 0.1, "m^3/s", FLOW_HINTS)
        plausible("PL_nom", self.PL_nom, 1e4, 1e8, "Pa", PRESSURE_HINTS)
        if self.F_s < self.F_c:
            raise ParameterError(f"F_s = {self.F_s:g} N must be >= F_c = {self.F_c:g} N")
        if self.h_g >= self.b:
            raise ParameterError(
                f"h_g = {self.h_g:g} m must be below b = {self.b:g} m (shallow groove)")
        if self.delta > DELTA_MAX_FRAC * self.r:
            raise ParameterError(
                f"delta = {self.delta:g} m is not a thin clearance for the spool radius "
                f"r = {self.r:g} m: the annular leakage and shear laws need delta <= "
                f"{DELTA_MAX_FRAC:g} r = {DELTA_MAX_FRAC * self.r:g} m")
        for side, dd in ((1, self.ddelta_1), (2, self.ddelta_2)):
            if self.delta + dd <= 0.0:
                raise ParameterError(
                    f"ddelta_{side} = {dd:g} m leaves no clearance: delta + ddelta_{side} "
                    f"must be > 0 (delta = {self.delta:g} m)")
        if self.shaft_ends not in (0.0, 1.0, 2.0):
            raise ParameterError(f"shaft_ends = {self.shaft_ends:g} must be 0, 1 or 2")
        if self.d_shaft >= 2.0 * self.r:
            raise ParameterError(
                f"d_shaft = {self.d_shaft:g} m must be below the spool diameter {2 * self.r:g} m")
        if self.Fo_mode not in (0.0, 1.0):
            raise ParameterError(f"Fo_mode = {self.Fo_mode:g} must be 0 (opening) or 1 (area)")
        if self.V_b0 <= math.pi * self.r**2 * self.x_stop:
            raise ParameterError(
                f"V_b0 = {self.V_b0:g} m^3 must exceed the swept volume pi r^2 x_stop = "
                f"{math.pi * self.r**2 * self.x_stop:g} m^3")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def paper_optimum(cls) -> ValveDesign:
        """The Table 3 design with the paper's fixed ``delta``, ``trim`` and assumed rest."""
        return cls()

    @classmethod
    def names(cls) -> list[str]:
        return [f.name for f in dataclasses.fields(cls)]

    @classmethod
    def field_info(cls) -> dict[str, dict[str, Any]]:
        """Name -> metadata (unit, description, source, bounds, group, default)."""
        out = {}
        for f in dataclasses.fields(cls):
            out[f.name] = dict(f.metadata, default=f.default)
        return out

    def with_values(self, **values: Any) -> ValveDesign:
        """A copy with some parameters changed; unknown names are refused (with the
        nearest known name)."""
        known = _field_names(type(self))
        for k in values:
            if k not in known:
                names = self.names()
                raise ParameterError(f"unknown design parameter {k!r}{_did_you_mean(k, names)}; "
                                     f"known: {', '.join(sorted(names))}")
        clean = {k: _number(k, v) for k, v in values.items()}
        cls = type(self)
        if cls.__post_init__ is not ValveDesign.__post_init__:  # a subclass's own checks
            return dataclasses.replace(self, **clean)
        # what dataclasses.replace gives, without re-checking the fields that keep their
        # (checked) values: the changed ones and every relation between fields are
        # checked (an optimiser builds a design per candidate: 21 us -> ~7 us)
        new = object.__new__(cls)
        new.__dict__.update(self.__dict__)
        new.__dict__.update(clean)
        new._check_fields([c for c in _field_checks(cls) if c[0] in clean])  # in field
        new._check_relations()  # order, as replace: the same first refusal
        return new

    def with_overrides(self, assignments: list[str] | None) -> ValveDesign:
        """Apply ``NAME=VALUE`` strings (the command line's ``--set``); VALUE is SI or
        carries a unit of the parameter's dimension (``r=13.3mm``, ``dPt=79bar``)."""
        values: dict[str, Any] = {}
        known = self.names()
        for a in assignments or []:
            if "=" not in a:
                raise ParameterError(f"--set {a!r} must have the form NAME=VALUE")
            k, v = (s.strip() for s in a.split("=", 1))
            # a known name's value may carry a unit: converted here, so that a message
            # names the option (unknown names are refused by with_values)
            values[k] = _number(k, v, f"--set {k}") if k in known and has_unit(v) else v
        return self.with_values(**values)

    def to_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    # ------------------------------------------------------------------ files
    @classmethod
    def from_toml(cls, path: str | Path, base: ValveDesign | None = None) -> ValveDesign:
        """Load a design from TOML: ``name = value`` pairs, optionally under ``[design]``.

        Parameters not in the file keep the values of ``base`` (default: the paper's).
        The file is read strictly (:func:`_toml_values`): UTF-8 text of at most
        :data:`TOML_MAX_BYTES`, no table but ``[design]``, no unknown key (the nearest
        known name is suggested), no key both at the top level and under ``[design]``,
        values that are numbers (SI) or strings with a unit of the parameter's
        dimension (``r = "13.3 mm"``; a string without a unit, a boolean, list or date
        is refused naming the key).

        Raises
        ------
        InputFileError
            Naming the file and what is wrong with it.
        """
        p = Path(path)
        where = f"design file {str(p)!r}"
        data = _toml_values(where, _read_text(p, where))
        try:
            return (base or cls()).with_values(**data)
        except ParameterError as e:
            raise InputFileError(f"{where}: {e}") from None

    def to_toml(self, path: str | Path | None = None, *, template: bool = False) -> str:
        """The design as TOML (all parameters, SI, units as comments); written to
        ``path`` if given.

        ``template=True`` gives :meth:`template_toml`'s fully commented text instead
        of one line per parameter.  Either text loads back unchanged with
        :meth:`from_toml` (``repr`` of a float round-trips exactly).
        """
        if template:
            text = self.template_toml()
        else:
            lines = ["# flowdivider valve design (SI units)", "[design]"]
            info = self.field_info()
            for name, value in self.to_dict().items():
                i = info[name]
                lines.append(f"{name} = {_toml_float(value)}  # [{i['unit']}] "
                             f"{i['description']}")
            text = "\n".join(lines) + "\n"
        if path is not None:
            Path(path).write_text(text, encoding="utf-8")
        return text

    def template_toml(self) -> str:
        """A commented TOML of every parameter, grouped by the field metadata ``group``.

        Each key is preceded by comments giving its meaning, unit, default (the paper
        design's value), accepted range, group and source; the value is this design's
        (SI).  TOML allows one table here (``[design]``), so the groups are comment
        headers inside it.  ``ValveDesign.from_toml`` of the text gives back ``self``.
        """
        info = self.field_info()
        groups: dict[str, list[str]] = {}
        for name, m in info.items():
            groups.setdefault(m["group"], []).append(name)
        lines = list(_TEMPLATE_HEAD) + ["", "[design]"]
        for group, names in groups.items():
            title = _GROUP_TITLES.get(group, group)
            lines += ["", f"# {'=' * 78}", f"# {group}: {title}", f"# {'=' * 78}"]
            for name in names:
                m = info[name]
                lo, hi = m["bounds"]
                rng = (f"{'(' if m['low_open'] else '['}{lo:g}, {hi:g}"
                       f"{')' if m['high_open'] else ']'}")
                lines += ["", f"# {name}: {m['description']}",
                          f"#   unit: {m['unit']}   default: {m['default']:.6g}   "
                          f"accepted range: {rng}   group: {group}",
                          f"#   source: {m['source']}",
                          f"{name} = {_toml_float(getattr(self, name))}  # [{m['unit']}]"]
        return "\n".join(lines) + "\n"


def _toml_float(v: float) -> str:
    """A float as a TOML number that reads back exactly (``repr``; TOML has inf, nan)."""
    return repr(float(v))


#: what each ``group`` of the field metadata means (template section headers)
_GROUP_TITLES = {
    "optimised": "the five parameters the paper optimised (Table 3)",
    "fixed": "fixed by the paper for the optimisation (Sec. 4)",
    "fluid": "the hydraulic oil, at the rated 40 degC",
    "operating": "the nominal operating point the design targets refer to",
    "assumed": "not given by the paper: defaults of the design reconstruction "
               "(docs/model.md)",
}

#: the head of :meth:`ValveDesign.template_toml`
_TEMPLATE_HEAD = (
    "# flowdivider valve design template: every parameter of ValveDesign.",
    "#",
    "# All values are SI: m, m^2, m^3, m^3/s, Pa, Pa s, kg, N, rad (13.3 mm is 0.0133).",
    "# Edit the values you need; a parameter left out keeps the paper design's",
    "# default, so you may delete every line you do not change.  Then:",
    "#   flowdivider design show --design FILE        the resolved design",
    "#   flowdivider simulate --design FILE           the standard test",
    "# Ranges: ( ) exclude the bound, [ ] include it.  Across parameters the design",
    "# also needs F_s >= F_c, h_g < b, delta <= 0.01 r, d_shaft < 2 r,",
    "# V_b0 > pi r^2 x_stop, shaft_ends in {0, 1, 2} and Fo_mode in {0, 1}.",
    "# Only the table [design] is allowed; values are numbers (SI) or strings with",
    "# a unit of the parameter's dimension, such as r = \"13.3 mm\" or dPt = \"79 bar\".",
)


#: largest design file read [bytes] (a design is a few kB; this refuses a wrong file,
#: such as a device or a data dump, before reading it whole)
TOML_MAX_BYTES = 1 << 20
#: the one table a design file may hold
TOML_TABLES = ("design",)


def _did_you_mean(name: str, known: Any) -> str:
    close = difflib.get_close_matches(name, list(known), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _read_text(p: Path, where: str) -> str:
    """The text of a design file: a regular file, at most TOML_MAX_BYTES, UTF-8."""
    try:
        if not p.is_file():
            what = "it does not exist" if not p.exists() else "it is not a regular file"
            raise InputFileError(f"{where} cannot be read: {what}")
        with p.open("rb") as fh:
            raw = fh.read(TOML_MAX_BYTES + 1)
    except OSError as e:
        raise InputFileError(f"{where} cannot be read: {e.strerror}") from None
    if len(raw) > TOML_MAX_BYTES:
        raise InputFileError(f"{where} is larger than {TOML_MAX_BYTES} bytes; a design "
                             "file is a short TOML text")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputFileError(
            f"{where} is not UTF-8 text (byte 0x{raw[e.start]:02x} at offset {e.start}); "
            "save it as UTF-8 TOML") from None


def _toml_values(where: str, text: str) -> dict[str, float]:
    """Name -> number from a design file's text, checked strictly (see ``from_toml``)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InputFileError(f"{where} is not valid TOML: {e}") from None
    known = ValveDesign.names()
    top = {k: v for k, v in data.items() if not isinstance(v, dict)}
    for k, v in data.items():
        if isinstance(v, dict) and k not in TOML_TABLES:
            raise InputFileError(
                f"{where}: unexpected table [{k}]{_did_you_mean(k, TOML_TABLES)}; the "
                "only table is [design]")
    if "design" in data and not isinstance(data["design"], dict):
        raise InputFileError(f"{where}: [design] must be a table, not a value")
    table = data.get("design", {})
    for k, v in table.items():
        if isinstance(v, dict):
            raise InputFileError(f"{where}: unexpected table [design.{k}]; [design] holds "
                                 "name = number pairs")
    twice = sorted(set(top) & set(table))
    if twice:
        raise InputFileError(
            f"{where}: {', '.join(twice)} given twice, at the top level and under "
            "[design]; keep one")
    values = {**top, **table}
    for k, v in values.items():
        if k not in known:
            raise InputFileError(f"{where}: unknown design parameter {k!r}"
                                 f"{_did_you_mean(k, known)}")
        if isinstance(v, str) and has_unit(v):
            try:
                values[k] = _number(k, v)
            except ParameterError as e:
                raise InputFileError(f"{where}: {e}") from None
        elif isinstance(v, bool) or not isinstance(v, int | float):
            raise InputFileError(f"{where}: {k} = {v!r} is not a number (a TOML "
                                 f"{_toml_type(v)}; write a number in SI units or a "
                                 "string with a unit, such as \"13.3 mm\")")
    return values


def _toml_type(v: Any) -> str:
    if isinstance(v, bool):
        return "boolean"
    if isinstance(v, str):
        return "string"
    if isinstance(v, list):
        return "array"
    return "date/time" if hasattr(v, "isoformat") else type(v).__name__


def _dimension(name: str) -> str:
    """The dimension (a key of ``units.DIMENSIONS``) of a field, from its metadata unit."""
    return METADATA_DIMENSIONS[ValveDesign.field_info()[name]["unit"]]


def _number(name: str, v: Any, label: str | None = None) -> float:
    """A field's value as a float (SI): a number, or a string with an optional unit of
    the field's dimension (``"13.3mm"``, ``"79bar"``), converted by
    :func:`flowdivider.units.parse_quantity`; ``label`` names the input in messages
    (default: the field's name)."""
    if isinstance(v, bool):
        raise ParameterError(f"{label or name} = {v!r} is not a number")
    if isinstance(v, str):
        return parse_quantity(v, _dimension(name), label or name)
    try:
        return float(v)
    except (TypeError, ValueError):
        raise ParameterError(f"{label or name} = {v!r} is not a number") from None


#: the five parameters the paper optimised (Tables 2-3), in the paper's order
OPTIMISED = ("r", "b", "dPt", "PoPt", "Fo")
#: the seven House-of-Quality parameters of Table 1
HOQ_PARAMETERS = ("r", "b", "delta", "dPt", "PoPt", "Fo", "trim")


def parameter_table_markdown() -> str:
    """The design parameters as a Markdown table (used to generate docs/model.md)."""
    rows = ["| name | default | unit | group | description | source |",
            "|---|---|---|---|---|---|"]
    for name, m in ValveDesign.field_info().items():
        rows.append(f"| `{name}` | {m['default']:.6g} | {m['unit']} | {m['group']} | "
                    f"{m['description']} | {m['source']} |")
    return "\n".join(rows)


if __name__ == "__main__":  # pragma: no cover
    print(parameter_table_markdown())
