"""The sampled law of the seed-001 FONTSM baselines (docs/equations.md#sall-sampled-law).

For MSTA-, AMSTA- and ASTA-FONTSM the map of ``(s, omega + xi)`` under the zero-order hold is taken
from the derived ``ds/dt`` and ``domega/dt``.  With ``xi`` constant over the sample the
``-k1 sig(s)^(1/2)`` term sets the band: the period-two orbit ``-b = b - Ts (k1 b^(1/2) + k2 b)``
gives ``b = (Ts k1 / (2 - Ts k2))^2``, of order Ts^2 (Levant), so a doubled ``k1`` quadruples it.
A short closed loop on the PDA plant measures a larger band: its TDE error ``xi`` changes from sample
to sample faster than the omega channel's sign gain can follow, which the map (``|d xi/dt| = 0``)
leaves out; the test measures that rate and asserts it exceeds the sign gain.
"""
import math

import numpy as np
import pytest

from smcgen.cases.pda.study import CASE
from smcgen.core.analysis import measured_band
from smcgen.core.symbolic import Vars
from smcgen.laws.pda.analysis import tde_error

RUN = 5000  # samples: 0.5 s at Ts = 1e-4 s
# the omega channel's largest sign gain: k3; rho_hat <= rho_max; k2_hat = theta3 k1_hat <= theta3 k1_max
SIGN_GAIN = {"pda_msta_fontsm": lambda v: v["k3"], "pda_amsta_fontsm": lambda v: v["rho_max"],
             "pda_asta_fontsm": lambda v: v["theta3"] * v["k1_max"]}
_RUNS: dict = {}


def _sampled(law):
    (sl,) = law.analysis().sampled(law.resolve())
    return sl


def _mutated(law, name: str, factor: float = 2.0):
    """``law`` with parameter ``name`` scaled by ``factor`` where its graph reads it."""
    base = type(law)

    def define(self, b):
        p0 = b.p
        b.p = Vars({**{n: p0[n] for n in p0}, name: factor * p0[name]})
        try:
            base.define(self, b)
        finally:
            b.p = p0

    cls = type(f"{base.__name__}Scaled", (base,), {"define": define, "__doc__": f"{base.__name__} with {name} x {factor:g}."})
    return CASE.with_plant(cls(law.Ts, name=f"{law.name}_{name}_x{factor:g}", **law.options))


def _run(key):
    if key not in _RUNS:
        cl = CASE.scenario("cos_T1").closed_loop(CASE, key).truncated(RUN)
        _RUNS[key] = (cl, cl.run_reference())
    return _RUNS[key]


@pytest.mark.parametrize("key", sorted(SIGN_GAIN))
def test_baseline_sampled_law_exists_and_is_finite(key):
    law = CASE.law(key)
    sl = _sampled(law)
    assert sl.order == "Ts^2" and sl.holds and "ultra-local model" in sl.discretisation
    assert math.isfinite(sl.band) and 0.0 < sl.band < law.analysis().SAMPLED_S0
    assert math.isfinite(sl.Ts_max) and sl.Ts_max > law.Ts
    check = sl.check()
    assert check.passed and not check.required and check.origin == "derived"


def test_msta_band_is_the_period_two_orbit_of_the_k1_term():
    law = CASE.law("pda_msta_fontsm")
    v, Ts = law.resolve(), law.Ts
    sl = _sampled(law)
    b = (Ts * v["k1"] / (2.0 - Ts * v["k2"])) ** 2
    assert sl.band == pytest.approx(b, rel=0.05)  # the omega channel (k3, k4) adds a few per cent
    assert sl.Ts_max == pytest.approx(2.0 / v["k1"], rel=0.05)  # |s(0)| = 1: Ts k1 < 2 |s|^(1/2)


@pytest.mark.parametrize("key", ["pda_msta_fontsm", "pda_amsta_fontsm"])
def test_doubled_k1_in_the_graph_quadruples_the_band(key):
    law = CASE.law(key)
    b1 = _sampled(law)
    b2 = _sampled(_mutated(law, "k1"))
    assert b2.band / b1.band == pytest.approx(4.0, rel=0.1)  # b ~ (Ts k1 / 2)^2
    assert b2.Ts_max == pytest.approx(b1.Ts_max / 2.0, rel=0.05)


def test_asta_doubled_theta3_in_the_graph_widens_the_band():
    """k2_hat = theta3 k1_hat is read off the graph: a doubled theta3 doubles the omega channel's sign gain."""
    law = CASE.law("pda_asta_fontsm")
    b1, b2 = _sampled(law), _sampled(_mutated(law, "theta3"))
    assert b2.band > b1.band * 1.01
    b3 = _sampled(_mutated(law, "theta3", 0.5))
    assert b3.band < b1.band


@pytest.mark.parametrize("key", sorted(SIGN_GAIN))
def test_measured_band_of_a_short_loop_beside_the_prediction(key):
    cl, run = _run(key)
    assert not run.diverged()
    sl = _sampled(cl.law)
    meas = measured_band(run["s"])
    assert math.isfinite(meas)
    # the measured band exceeds the prediction: the map holds xi constant over the sample ...
    assert meas > sl.band
    # ... and the loop's TDE error moves faster than the omega channel can follow
    dxi = np.diff(tde_error(run, cl.values["Mbar"])) / cl.law.Ts
    assert float(np.max(np.abs(dxi))) > SIGN_GAIN[key](cl.values)


def test_trajectory_table_sets_the_measured_band_beside_the_predicted_one():
    from smcgen.core.analysis import trajectory_table
    cl, run = _run("pda_msta_fontsm")
    tab = trajectory_table("t", "t", [("cos_T1", "MSTA-FONTSM", cl.law, run, cl.values)])
    (row,) = [r for r in tab.rows if str(r[2]).startswith("sampled law (s")]
    assert row[-2] == pytest.approx(_sampled(cl.law).band) and row[-1] == pytest.approx(measured_band(run["s"]))


# --- the Section 3 reaching laws on ds/dt = u + xi ----------------------------------------------------------

REACHING = ["pda_sta_reaching", "pda_msta1_reaching", "pda_msta2_reaching", "pda_fsta_reaching"]


def _reach_run(key, law=None):
    from smcgen.core.simulate import ClosedLoop
    from smcgen.laws.pda.analysis import REACH_S0
    law = law or CASE.law(key)
    N = RUN
    t = law.Ts * np.arange(N)
    return ClosedLoop(law, law.plant, N, {"s_ref": np.zeros(N)}, dist=3.0 * np.sin(t)[:, None], x0=(REACH_S0,)).run_reference()


@pytest.mark.parametrize("key", REACHING)
def test_reaching_law_sampled_band_contains_the_measured_one(key):
    law = CASE.law(key)
    sl = _sampled(law)
    assert sl.order == "Ts^2" and sl.holds and "ds/dt = u + xi" in sl.discretisation
    assert math.isfinite(sl.band) and 0.0 < sl.band < 1e-4 and math.isfinite(sl.Ts_max) and sl.Ts_max > law.Ts
    run = _reach_run(key, law)
    s = np.abs(run["s"])
    tail = float(np.max(s[s.size // 2:]))  # as the map's band: the largest |s| over the second half
    assert math.isfinite(measured_band(run["s"]))
    # the loop settles about 15 % above the band (both about 30 Ts^2): the band is that of one orbit of the
    # map with d xi/dt = L sign(z), which is not monotone in L (test below), so it is the order, not a bound
    assert sl.band < tail < 1.3 * sl.band


def test_reaching_law_band_is_an_orbit_not_monotone_in_the_rate_bound():
    """Why the measured STA band exceeds the prediction: at L = 2.9 (xi = 3 sin t moves at 3 cos t <= 3) the map's
    orbit settles wider than at L = 3 and contains the measured band."""
    import sympy as sp
    from smcgen.core.analysis import sampled_twisting_law
    law = CASE.law("pda_sta_reaching")
    v = law.resolve()
    s, z = sp.symbols("s z", real=True)
    sdot, wdot = -v["k1"] * sp.sqrt(sp.Abs(s)) * sp.sign(s) + z, -v["k2"] * sp.sign(s)
    from smcgen.laws.pda.analysis import REACH_S0
    b3 = sampled_twisting_law("s", sdot, wdot, s, z, {}, law.Ts, REACH_S0, 3.0, "Euler").band
    b29 = sampled_twisting_law("s", sdot, wdot, s, z, {}, law.Ts, REACH_S0, 2.9, "Euler").band
    assert b3 == pytest.approx(_sampled(law).band, rel=1e-9)  # the law's map is this one (read off its graph)
    run = _reach_run("pda_sta_reaching", law)
    tail = float(np.max(np.abs(run["s"])[RUN // 2:]))
    assert b29 > b3 and b29 >= 0.99 * tail


def test_reaching_law_doubled_k1_in_the_graph_about_quadruples_the_band():
    """STA: k1 doubled where the graph reads it; the band ~ (Ts k1 / 2)^2 (here 2.5e-7 of 3.0e-7), so about x 4."""
    law = CASE.law("pda_sta_reaching")
    b1, b2 = _sampled(law), _sampled(_mutated(law, "k1"))
    assert b1.band == pytest.approx((law.Ts * law.resolve()["k1"] / 2.0) ** 2, rel=0.3)
    assert 3.0 < b2.band / b1.band < 5.0


def test_implicit_reaching_steps_have_no_explicit_map():
    assert CASE.law("pda_sta_reaching", discretisation="implicit").analysis() is None
