"""LuGre friction (Canudas de Wit et al. 1995): a stuck spool stays stuck, a loaded one
slides, and the friction dead band of ``flowdivider steady`` against a hand calculation.

Breakaway level of the Table 3 design: ``g(0) = F_s + shaft_ends F_seal = 4 + 2 x 2 =
8 N`` (design.py: land friction 4 N, two shaft seal glands of 2 N each); "F" below.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flowdivider import model as m
from flowdivider.cli.main import main
from flowdivider.design import ValveDesign
from flowdivider.physics import lugre_bristle_rate, lugre_force, stribeck_level
from flowdivider.sizing import size_design
from flowdivider.steady import static_equilibrium

D = ValveDesign()
F_BREAK = 4.0 + 2 * 2.0  # N, by hand from the defaults (F_s + 2 glands x F_seal)


def test_breakaway_level_is_lands_plus_glands():
    assert D.F_s + D.shaft_ends * D.F_seal == pytest.approx(F_BREAK)


# ------------------------------------------------------------------ (a) stuck and sliding
def _rest_state(p, u, held: float) -> np.ndarray:
    """A spool at rest whose pressures are steady with a net hydraulic + flow force
    ``-held`` [N] on it, and its bristles relaxed (``z = 0``): the friction contact
    has to take up the load itself."""
    y = static_equilibrium(p, u, friction_offset=held)
    y[m.S_Z] = 0.0
    return y


def _integrate(y0, p, u, t):
    # scipy Radau directly on the model (constant inputs); atol 1e-8 of each state's
    # scale, i.e. 1e-11 m in x: a hundred times finer than the 1e-9 m asserted below
    sol = solve_ivp(lambda _t, y: m.rhs(y, p, u), (0.0, t[-1]), y0, method="Radau",
                    rtol=1e-8, atol=1e-8 * m.STATE_SCALE, t_eval=t)
    assert sol.status == 0
    return sol.y


@pytest.fixture(scope="module")
def nominal():
    s = size_design(D)
    p = m.build_params(D)
    u = np.array([D.Qs_nom, 0.5, s.A_L, s.A_L, 0.0, 0.0])
    return p, u


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_spool_below_breakaway_is_stuck(nominal, sign):
    # Net force 0.5 F: the bristles take it up elastically (presliding, sigma0 z), the
    # spool settles within ~0.5 s (the end chambers' oil must pass the grooves) and then
    # does not move: drift below 1e-9 m over the next second (issue 10).  The old
    # tanh friction gave zero force at v = 0, so this spool would have crept on.
    p, u = nominal
    y0 = _rest_state(p, u, sign * 0.5 * F_BREAK)
    x0 = y0[m.S_X]
    Y = _integrate(y0, p, u, [0.0, 1.0, 2.0])
    assert abs(Y[m.S_X, 2] - Y[m.S_X, 1]) < 1e-9
    # the settling motion is presliding, about 0.5 F / (sigma0 + k_hyd) ~ 1 um
    assert abs(Y[m.S_X, 1] - x0) < 2e-6
    # the friction force holds the load: sigma0 |z| < F (stuck, not at the sliding level)
    assert abs(p[m.P_SIG0] * Y[m.S_Z, 2]) < F_BREAK


def test_spool_above_breakaway_slides_to_the_band_edge(nominal):
    # Net force 1.5 F: breakaway, the spool slides toward the centre until the net force
    # falls to the friction level, i.e. to the stick band's edge (the static solve with
    # friction_offset = +F).  The released spool overshoots the edge slightly as its
    # bristles relax: it ends 0.9 % inside (measured); 2 % allowed.
    p, u = nominal
    y0 = _rest_state(p, u, 1.5 * F_BREAK)
    edge = static_equilibrium(p, u, friction_offset=F_BREAK)[m.S_X]
    Y = _integrate(y0, p, u, [0.0, 6.0])
    moved = y0[m.S_X] - Y[m.S_X, 1]
    # the bristles can take up at most g/sigma0 = 2 um (z stays bounded by it, Canudas de
    # Wit 1995, Property 1): anything more is sliding (measured: 9.3 um)
    assert moved > 3.0 * F_BREAK / p[m.P_SIG0]
    assert Y[m.S_X, 1] == pytest.approx(edge, rel=0.02)
    out = m.outputs(Y[:, 1], p, u)
    net = out[m.O_FHYD] + out[m.O_FFLOW] + out[m.O_FSTOP]
    assert -F_BREAK <= net < -0.98 * F_BREAK  # held at (just inside) breakaway


# ------------------------------------------------------------------ (b) LuGre equations
SIG0, SIG1, FC, FS, VS, EPS = 4e6, 2.4e3, 4.0, 6.0, 1e-3, 1e-9


def test_stribeck_level_hand_values():
    # g(v) = F_c + (F_s - F_c) exp(-(v/v_s)^2): F_s at rest, F_c + 2/e at v_s, F_c beyond
    assert stribeck_level(0.0, FC, FS, VS) == pytest.approx(FS, rel=1e-15)
    assert stribeck_level(VS, FC, FS, VS) == pytest.approx(FC + 2.0 / math.e, rel=1e-12)
    assert stribeck_level(-10 * VS, FC, FS, VS) == pytest.approx(FC, rel=1e-12)


@pytest.mark.parametrize("v", [1e-6, 1e-4, 1e-2, -1e-3])
def test_steady_sliding_bristle_and_force(v):
    # dz/dt = 0 at z = g(v) v / (sigma0 |v|_eps): -> g/sigma0 (sign of v) for |v| >> eps
    # (|v|_eps = sqrt(v^2 + eps^2) - eps differs from |v| by at most eps: relative
    # 1e-3 at v = 1e-6 m/s), and the force sigma0 z + sigma1 * 0 is g(v).
    g = stribeck_level(v, FC, FS, VS)
    z_ss = math.copysign(g / SIG0, v)
    assert lugre_bristle_rate(v, z_ss, g, SIG0, EPS) == pytest.approx(0.0, abs=2e-3 * abs(v))
    assert lugre_force(z_ss, 0.0, SIG0, SIG1) == pytest.approx(math.copysign(g, v), rel=1e-12)


def test_steady_sliding_reached_by_integration():
    # integrate dz/dt from z = 0 at a constant 1 mm/s: z -> g/sigma0 with the time
    # constant g/(sigma0 |v|) = 1.5 ms; after 20 ms it is there to 1e-5
    v = 1e-3
    g = stribeck_level(v, FC, FS, VS)
    sol = solve_ivp(lambda _t, z: [lugre_bristle_rate(v, z[0], g, SIG0, EPS)], (0, 0.02),
                    [0.0], method="Radau", rtol=1e-10, atol=1e-16)
    assert sol.y[0, -1] == pytest.approx(g / SIG0, rel=1e-5)


def test_presliding_stiffness_is_sigma0():
    # at rest |v|_eps = 0: dz/dt = v exactly, so a small displacement dx loads the
    # bristles by dz = dx and the force by sigma0 dx (Canudas de Wit 1995, Sec. 2)
    assert lugre_bristle_rate(0.0, 1e-6, FS, SIG0, EPS) == 0.0
    assert lugre_bristle_rate(1e-12, 0.0, FS, SIG0, EPS) == pytest.approx(1e-12, rel=1e-15)
    dx = 1e-8
    assert lugre_force(dx, 0.0, SIG0, SIG1) / dx == pytest.approx(SIG0, rel=1e-15)
    # bristle damping: sigma1 dz/dt
    assert lugre_force(0.0, 1e-6, SIG0, SIG1) == pytest.approx(SIG1 * 1e-6, rel=1e-15)


# ------------------------------------------------------------------ (c) the band by hand
def _smooth_ramp(z: float, eps: float) -> float:
    return 0.5 * (z + math.sqrt(z * z + eps * eps))


def test_steady_json_stick_band_against_hand_force_balance(capsys):
    # At each edge of the band the spool is at rest holding F (LuGre: sigma0 z = F):
    #   A_e1 P_b1 - A_e2 P_b2 + F_flow + F_stop = -friction_offset,  offset = -+F
    # with, by hand: A_e1 = A_e2 = pi r^2 - pi d_shaft^2 / 4 (shaft through both ends),
    # F_flow = K_f [A_v2 (P_a2 - P_L2) - A_v1 (P_a1 - P_L1)], K_f = 2 Cd Cv cos 69 deg
    # (Merritt 1967 Eq. 5-24; 0.4285), and the end stops' smoothing tail
    # F_stop = -k [ramp(x - x_s) - ramp(-x - x_s)] (4e-4 N here).  Tolerance 1e-5 N:
    # the solver's force residual is below 1e-9 of A_e x 0.1 MPa = 6e-8 N.
    assert main(["steady", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    a_e = math.pi * 0.0133**2 - math.pi * 0.006**2 / 4.0
    k_f = 2 * 0.61 * 0.98 * math.cos(math.radians(69.0))
    assert k_f == pytest.approx(0.4285, abs=1e-4)
    offsets = []
    for e in r["stick_band_edges"]:
        f_flow = k_f * (e["A_v2"] * (e["Pa2"] - e["PL2"]) - e["A_v1"] * (e["Pa1"] - e["PL1"]))
        f_stop = -1e8 * (_smooth_ramp(e["x"] - 1.5e-3, 1e-6) - _smooth_ramp(-e["x"] - 1.5e-3,
                                                                             1e-6))
        lhs = a_e * e["Pb1"] - a_e * e["Pb2"] + f_flow + f_stop
        assert lhs == pytest.approx(-e["friction_offset"], abs=1e-5)
        assert e["F_flow"] == pytest.approx(f_flow, rel=1e-9)
        offsets.append(e["friction_offset"])
    assert sorted(offsets) == pytest.approx([-F_BREAK, F_BREAK], rel=1e-12)
    lo, hi = r["stick_band_percent"]
    # signed error at each edge, recomputed from its flows (Eq. 6 at 50:50: Q_s/2 each)
    for e, b in zip(r["stick_band_edges"], (lo, hi), strict=True):
        assert ((e["QL1"] - 5e-4) - (e["QL2"] - 5e-4)) / 1e-3 * 100 == pytest.approx(
            b, rel=1e-9)
    # the valve is mirror symmetric at 50:50 (shaft through both ends): a band
    # symmetric about the friction-free error 0, Eq. 8 = |signed error| at each edge
    assert lo < r["error_percent"] < hi
    assert lo == pytest.approx(-hi, rel=1e-6)
    assert r["stick_band_ess_percent"] == pytest.approx([abs(lo), abs(hi)], rel=1e-12)
    assert r["stick_band_x"][0] < 0.0 < r["stick_band_x"][1]


def test_stick_band_force_balance_with_a_one_sided_shaft(capsys):
    # The same hand balance with the shaft through the b1 end only: A_e1 = pi r^2 -
    # pi d^2/4, A_e2 = pi r^2 (hand values below).  Swapping the two areas would miss
    # each edge by a_sh (Pb1 - Pb2) (over 1 N here, asserted), far above the 1e-5 N
    # tolerance, so this pins which end the shaft's area comes off.
    assert main(["steady", "--json", "--set", "shaft_ends=1"]) == 0
    r = json.loads(capsys.readouterr().out)
    a_full = math.pi * 0.0133**2
    a_sh = math.pi * 0.006**2 / 4.0
    k_f = 2 * 0.61 * 0.98 * math.cos(math.radians(69.0))
    for e in r["stick_band_edges"]:
        f_flow = k_f * (e["A_v2"] * (e["Pa2"] - e["PL2"]) - e["A_v1"] * (e["Pa1"] - e["PL1"]))
        f_stop = -1e8 * (_smooth_ramp(e["x"] - 1.5e-3, 1e-6) - _smooth_ramp(-e["x"] - 1.5e-3,
                                                                             1e-6))
        lhs = (a_full - a_sh) * e["Pb1"] - a_full * e["Pb2"] + f_flow + f_stop
        assert lhs == pytest.approx(-e["friction_offset"], abs=1e-5)
        assert abs(a_sh * (e["Pb1"] - e["Pb2"])) > 1.0  # the swap would be visible
    # one gland's friction only: F = F_s + 1 x F_seal = 6 N
    assert sorted(e["friction_offset"] for e in r["stick_band_edges"]) == pytest.approx(
        [-6.0, 6.0], rel=1e-12)
    # the bias shifts the spool toward b1 and the ratio off 50:50 (tests of the shaft)
    assert r["x"] < 0.0 and r["QL1"] < r["QL2"]
