"""The paper's own numbers, with where each comes from.

Source: Wiens, Burton, Schoenau & Ruan, "Optimization and experimental verification of a
variable ratio flow divider valve" (the project's specification, ``shared/paper``).  Units are SI
except where a field name says otherwise; the tables' ``E_CUDY`` values are in litres
as printed (``ecudy_L``) and converted to m^3 in ``ecudy``.
"""

from __future__ import annotations

from dataclasses import dataclass

CITATION = ("T. Wiens, R. Burton, G. Schoenau, J. Ruan, 'Optimization and experimental "
            "verification of a variable ratio flow divider valve' (Sections 4-5, Tables 1-5, "
            "Figs. 9 and 13)")

#: Table 3: optimised parameters [m, m, Pa, -, -]
TABLE3 = {"r": 13.3e-3, "b": 1.35e-3, "dPt": 7.91e6, "PoPt": 0.886, "Fo": 0.421}
#: Sec. 4: fixed by the manufacturer, not optimised [m]
FIXED = {"delta": 3e-6, "trim": 0.8e-3}

#: Tables 1-2: House of Quality.  Objective weights (None = "D", a demand) and 0-4
#: scores of each parameter on each objective (blank cells read as 0).
HOQ_PARAMETERS = ("r", "b", "delta", "dPt", "PoPt", "Fo", "trim")
HOQ_OBJECTIVES = ("steady_state_error", "dynamic_error", "pressure_loss", "stability",
                  "cost")
HOQ_WEIGHTS = {"steady_state_error": 3, "dynamic_error": 3, "pressure_loss": 1,
               "stability": None, "cost": 2}
TABLE1 = {
    "steady_state_error": (4, 3, 4, 4, 2, 1, 4),
    "dynamic_error": (3, 3, 1, 4, 2, 3, 1),
    "pressure_loss": (0, 1, 0, 4, 2, 3, 0),
    "stability": (4, 2, 1, 3, 1, 1, 1),
    "cost": (2, 2, 4, 0, 0, 0, 3),
}
#: Table 2: the simplified House of Quality used for the optimisation
TABLE2_PARAMETERS = ("r", "b", "dPt", "PoPt", "Fo")
TABLE2 = {k: tuple(v[HOQ_PARAMETERS.index(p)] for p in TABLE2_PARAMETERS)
          for k, v in TABLE1.items() if k != "cost"}


@dataclass(frozen=True)
class RigRow:
    """One row of Table 4 or 5 (averages of several trials) or one figure's test."""

    source: str
    Qs: float        # source flow [m^3/s]
    dP_fixed: float  # pressure drop across the fixed orifices [Pa]
    dP_L: float      # load pressure difference after the step [Pa]
    ess_percent: float  # %E_ss [%]
    ecudy_L: float | None  # E_CUDY as printed [L]

    @property
    def ecudy(self) -> float | None:
        """E_CUDY in m^3 (the nomenclature's unit)."""
        return None if self.ecudy_L is None else self.ecudy_L * 1e-3


#: Table 4: Q_s = 4.99e-4 m^3/s (29.9 L/min), dP_L = 1630 kPa
TABLE4 = (
    RigRow("Table 4", 4.99e-4, 154e3, 1630e3, 1.23, -0.712),
    RigRow("Table 4", 4.99e-4, 430e3, 1630e3, 0.87, -0.549),
    RigRow("Table 4", 4.99e-4, 1459e3, 1630e3, 0.73, -0.386),
)
#: Table 5: Q_s = 4.96e-4 m^3/s (29.8 L/min), dP_fixed = 534 kPa
TABLE5 = (
    RigRow("Table 5", 4.96e-4, 534e3, 679e3, 0.070, -0.348),
    RigRow("Table 5", 4.96e-4, 534e3, 1649e3, 0.734, -0.430),
    RigRow("Table 5", 4.96e-4, 534e3, 3350e3, 1.257, -0.425),
)
#: Fig. 9 / Sec. 5 text: the first step test (1.23 % and -0.55 L quoted in the text)
FIG9 = RigRow("Fig. 9", 4.99e-4, 427e3, 1640e3, 1.23, -0.55)
#: Fig. 13: spool centred and "fully counter-clockwise" (angle not given)
FIG13 = {"Qs": 4.96e-4, "dP_fixed": 553e3, "dP_L": 1649e3}

#: the trends the paper reports (Sec. 5)
TRENDS = (
    "steady-state and cumulative dynamic error fall as dP_fixed rises (Table 4)",
    "steady-state error grows with the load pressure difference dP_L (Table 5)",
    "rotating the spool changes the ratio in the direction Eq. 6 predicts (Fig. 13)",
)
