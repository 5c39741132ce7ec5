"""Hydraulic oil properties.

Defaults are those of a mineral oil ISO VG 32 near 40 degC (``docs/model.md``):

* density ``rho`` = 870 kg/m^3 (typical mineral hydraulic oil at 15-40 degC);
* dynamic viscosity ``mu`` = 0.03 Pa s (ISO VG 32: 32 cSt at 40 degC, x 870 kg/m^3
  = 0.028 Pa s, rounded as in the design reconstruction);
* effective bulk modulus ``beta`` = 1.0e9 Pa (pure oil 1.4-1.7 GPa; entrained air
  and hoses lower the effective value, Merritt 1967 sec. 2.3).

Viscosity versus temperature follows the ASTM D341 (Walther) relation
``log10(log10(nu + 0.7)) = A - B log10(T)`` with ``nu`` in cSt and ``T`` in K,
fitted through two reference points (ISO 3448 grades are specified at 40 degC;
the 100 degC value is the usual second point).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from flowdivider.errors import ParameterError
from flowdivider.validate import in_range, positive

KELVIN = 273.15


@dataclass(frozen=True)
class HydraulicOil:
    """A hydraulic oil with a Walther viscosity-temperature line.

    Parameters
    ----------
    rho : float
        Density [kg/m^3].
    beta : float
        Effective bulk modulus [Pa].
    nu40, nu100 : float
        Kinematic viscosity at 40 degC and 100 degC [m^2/s]
        (ISO VG 32 mineral oil: 32 cSt and 5.4 cSt, a typical VI ~100 oil).
    alpha_T : float
        Volumetric thermal expansion coefficient [1/K] (mineral oils 6.4-7.5e-4 1/K;
        ASTM D1250 / API MPMS 11.1 tables for lubricating oils), so that
        ``rho(T) = rho / (1 + alpha_T (T - 40 degC))``.
    beta_T : float
        Relative fall of the bulk modulus per kelvin [1/K]: ``beta(T) = beta (1 -
        beta_T (T - 40 degC))``, floored at 20 % of ``beta`` (mineral oil tangent bulk
        modulus falls about 0.4 %/K near 40 degC; Totten, *Handbook of Hydraulic Fluid
        Technology*, 2000, ch. 3, bulk-modulus data).

    ``rho`` and ``beta`` are the values at the rated 40 degC.
    """

    rho: float = 870.0
    beta: float = 1.0e9
    nu40: float = 32.0e-6
    nu100: float = 5.4e-6
    alpha_T: float = 7.0e-4
    beta_T: float = 4.0e-3

    def __post_init__(self) -> None:
        positive("rho", self.rho, "kg/m^3")
        positive("beta", self.beta, "Pa")
        positive("nu40", self.nu40, "m^2/s")
        positive("nu100", self.nu100, "m^2/s")
        in_range("alpha_T", self.alpha_T, 0.0, 1e-2, low_open=False, unit="1/K")
        in_range("beta_T", self.beta_T, 0.0, 0.05, low_open=False, unit="1/K")
        if not self.nu100 < self.nu40:
            raise ParameterError(
                f"nu100 = {self.nu100:g} m^2/s must be below nu40 = {self.nu40:g} m^2/s "
                "(viscosity falls with temperature)")

    def _walther(self) -> tuple[float, float]:
        """Walther constants (A, B) through the two reference points (ASTM D341)."""
        t1, t2 = 40.0 + KELVIN, 100.0 + KELVIN
        z1 = math.log10(math.log10(self.nu40 * 1e6 + 0.7))
        z2 = math.log10(math.log10(self.nu100 * 1e6 + 0.7))
        b = (z1 - z2) / (math.log10(t2) - math.log10(t1))
        a = z1 + b * math.log10(t1)
        return a, b

    def kinematic_viscosity(self, temperature_c: float) -> float:
        """Kinematic viscosity [m^2/s] at ``temperature_c`` [degC] (ASTM D341).

        ``log10(log10(nu_cSt + 0.7)) = A - B log10(T_K)``.  Valid for mineral oils
        roughly from -20 degC to 150 degC (the standard's own range).
        """
        t = in_range("temperature_c", temperature_c, -40.0, 200.0, unit="degC") + KELVIN
        a, b = self._walther()
        nu_cst = 10.0 ** (10.0 ** (a - b * math.log10(t))) - 0.7
        return nu_cst * 1e-6

    def dynamic_viscosity(self, temperature_c: float = 40.0) -> float:
        """Dynamic viscosity ``mu = rho nu`` [Pa s] at ``temperature_c`` [degC]."""
        return self.density(temperature_c) * self.kinematic_viscosity(temperature_c)

    def density(self, temperature_c: float = 40.0) -> float:
        """Density [kg/m^3] at ``temperature_c`` [degC] (linear thermal expansion)."""
        dT = in_range("temperature_c", temperature_c, -40.0, 200.0, unit="degC") - 40.0
        return self.rho / (1.0 + self.alpha_T * dT)

    def bulk_modulus(self, temperature_c: float = 40.0) -> float:
        """Effective bulk modulus [Pa] at ``temperature_c`` [degC]."""
        dT = in_range("temperature_c", temperature_c, -40.0, 200.0, unit="degC") - 40.0
        return self.beta * max(1.0 - self.beta_T * dT, 0.2)

    def factors(self, temperature_c: float) -> tuple[float, float, float]:
        """``(rho, mu, beta)`` at ``temperature_c`` over their values at 40 degC [-].

        A design states its fluid at the rated 40 degC; a run at another temperature
        scales those values by these factors and never re-sizes the valve.
        """
        if temperature_c == 40.0:  # the rated temperature: exactly 1 (no round-off)
            return 1.0, 1.0, 1.0
        f_rho = self.density(temperature_c) / self.rho
        f_mu = self.dynamic_viscosity(temperature_c) / self.dynamic_viscosity(40.0)
        return f_rho, f_mu, self.bulk_modulus(temperature_c) / self.beta


#: the rated temperature at which a design's ``rho``, ``mu`` and ``beta`` are stated [degC]
RATED_TEMPERATURE = 40.0
#: the oil whose temperature dependence scales a design's fluid properties
DEFAULT_OIL = HydraulicOil()
