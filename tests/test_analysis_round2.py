"""The derived analysis, second round: computed paper relations, no fixed pass, no internal error, cache keys.

docs/equations.md#sall-analysis-round-two.  Every check here can fail: the relation helper is
given thresholds in each order, the informational lines are driven to their failing side, the
evidence that replaced a fixed ``True`` is fed a plant gain that does not exist.
"""
import math

import pytest

from _mutations import output_mutated
import sympy as sp

from smcgen.core.analysis import threshold_relation
from smcgen.laws.pda.analysis import gain_evidence


def test_threshold_relation_is_computed_in_each_direction():
    a, b = sp.symbols("a b", positive=True)
    assert threshold_relation(a + b, b + a) == "same"
    # x < a + b derived; the printed x < a excludes more: stronger (sufficient for the derived one)
    assert threshold_relation(a + b, a, side="upper") == "stronger"
    assert threshold_relation(a, a + b, side="upper") == "weaker"
    # x > a (derived) against the printed x > a + b: the printed excludes more
    assert threshold_relation(a, a + b, side="lower") == "stronger"
    c = sp.Symbol("c", real=True)
    assert threshold_relation(c, 1, side="upper") == "differs"  # sign of c - 1 unknown without values
    assert threshold_relation(c, 1, {"c": 3.0}, side="upper") == "stronger"
    assert threshold_relation(None, a).startswith("differs")
    assert threshold_relation(sp.nan, a).startswith("differs")


def test_plant_gain_evidence_fails_without_a_finite_gain():
    facts = {"order_ua": 2, "M_value": 0.5, "M": sp.Symbol("M")}
    assert gain_evidence(facts).applies
    assert not gain_evidence({**facts, "M_value": math.inf}).applies
    assert not gain_evidence({**facts, "M_value": 0.0}).applies
    assert not gain_evidence({**facts, "order_ua": 3}).applies


@pytest.fixture(scope="module")
def ann():
    from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import TDEANNGFOFTSMCMFIPIDC
    return TDEANNGFOFTSMCMFIPIDC(2e-5, L=100)


def test_gtestd_reaching_time_is_informational_and_can_fail(ann):
    v = ann.resolve()
    ok = {c.name: c for c in ann.conditions(v)}
    rt = ok["reaching_time_bound"]
    assert rt.required is False and rt.passed and "informational" in rt.detail
    assert rt.paper_relation == "stronger"  # the printed kappa drops eta sigma_a,max from the margin
    big = {c.name: c for c in ann.conditions(v, {"sigma_a_max": 2 * v["kappa"] / v["eta"]})}
    assert not big["reaching_time_bound"].passed and math.isinf(big["reaching_time_bound"].value)
    assert not big["negative_definite"].passed
    assert ok["negative_definite"].paper_relation == "same"


def test_pda_step1_relation_names_the_dropped_terms():
    from smcgen.laws.pda.afsta_fontsm import AFSTAFONTSM
    law = AFSTAFONTSM(1e-4, L=20)
    c = {c.name: c for c in law.conditions(law.resolve())}
    rel = c["reaching_step1"].paper_relation
    assert rel.startswith("differs") and "k1_hat" in rel and "omega" in rel
    assert c["P_positive_definite"].applies and c["tde_gain_ratio"].applies


def test_renamed_subclass_picks_its_form_from_the_structure(tmp_path, monkeypatch):
    from smcgen.laws.pda.afsta_fontsm import AFSTAFONTSM
    from smcgen.laws.pda.msta_fontsm import MSTAFONTSM
    import smcgen.core.analysis as analysis

    class MyController(MSTAFONTSM):  # no name of a paper's law: the form comes from analysis_class
        pass

    cache = tmp_path / "cache"
    cache.mkdir(mode=0o700)
    monkeypatch.setenv("SMCGEN_CACHE", str(cache))
    analysis._CACHE.clear()
    law = MyController(1e-4, L=20)
    c = {c.name: c for c in analysis.checked_conditions(law, law.resolve())}
    assert c["closed_loop_surface"].applies and c["closed_loop_surface"].passed
    # the class is part of the cache key: the renamed copy and the original do not share an entry
    from smcgen.core.analysis import law_key
    assert law_key(law) != law_key(MSTAFONTSM(1e-4, L=20))
    assert law_key(AFSTAFONTSM(1e-4, L=20)) != law_key(AFSTAFONTSM(1e-4, L=20, k3_placement="outside"))


def test_unbounded_lyapunov_bound_is_a_failed_condition_not_an_internal_error(monkeypatch):
    import casadi as ca
    import smcgen.laws.blocks.switching as switching_mod
    from smcgen.core.analysis import checked_conditions
    from smcgen.core.mathview import items
    from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import TDEANNGFOFTSMCMFIPIDC
    monkeypatch.setattr(switching_mod, "sign", ca.tanh)  # the seed-000 Lyapunov bound no longer applies
    law = TDEANNGFOFTSMCMFIPIDC(2e-5, L=100)
    c = {c.name: c for c in checked_conditions(law, law.resolve())}
    assert not c["negative_definite"].passed and c["negative_definite"].applies is False
    text = [m.text() for m in items(law) if m.name == "Lyapunov bound (derived)"]
    assert text and "no bound" in text[0]


def test_nan_value_fails_and_a_broken_analysis_is_one_failed_condition():
    from smcgen.core.analysis import checked_conditions
    from smcgen.core.law import CheckResult
    from smcgen.laws.tde_sliding_mode import TDESlidingMode

    class NaNLaw(TDESlidingMode):
        def conditions(self, values, assumptions=None):
            return [CheckResult("x", "x < 1", "", True, value=float("nan"), bound=1.0)]

    class Broken(TDESlidingMode):
        def conditions(self, values, assumptions=None):
            raise TypeError("invalid NaN comparison")

    law = NaNLaw(1e-3, output="y", order=1, control="u")
    (c,) = checked_conditions(law, law.resolve())
    assert not c.passed and "NaN" in c.detail
    law = Broken(1e-3, output="y", order=1, control="u")
    (c,) = checked_conditions(law, law.resolve())
    assert c.name == "analysis" and not c.passed and c.applies is False and "invalid NaN comparison" in c.detail


# --- item: what the plant receives is the analysed control --------------------------------------------

def _applies(law):
    from smcgen.core.analysis import checked_conditions
    checks = checked_conditions(law, law.resolve())
    bad = [e for c in checks for e in c.evidence if not e.applies]
    return all(c.applies is not False for c in checks), bad


def _tdesm(**kw):
    return dict(Ts=1e-3, output="theta", order=2, control="V", gains={"chi": 1500.0, "lam": 20.0, "kappa": 200.0, "Delta": 0.5},
                assume={"chi_plant": 1250.0, "G_tilde_max": 50.0}, **kw)


@pytest.mark.parametrize("fn, caught", [(lambda u: -u, True), (lambda u: 2.0 * u, True), (lambda u: u + 0.5, True),
                                        (lambda u: (u + 1.0) - 1.0, False), (lambda u: 0.5 * (u + u), False)])
def test_tdesm_output_after_the_tag(fn, caught):
    from smcgen.laws.tde_sliding_mode import TDESlidingMode
    ok, bad = _applies(output_mutated(TDESlidingMode, "V", fn, **_tdesm()))
    assert ok is not caught
    if caught:
        assert any("output V" in e.differs for e in bad), bad


@pytest.mark.parametrize("which", ["gtestd", "pda", "fomr"])
def test_proposed_law_output_sign_flipped_after_the_tag(which):
    if which == "gtestd":
        from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import TDEANNGFOFTSMCMFIPIDC as cls
        kw, out = dict(Ts=2e-5, L=100), "alpha"
    elif which == "pda":
        from smcgen.laws.pda.afsta_fontsm import AFSTAFONTSM as cls
        kw, out = dict(Ts=1e-4, L=20), "u"
    else:
        from smcgen.laws.fomr.fst_smc import FSTSMCRetuned as cls
        kw, out = dict(Ts=1e-3), "delta_f"
    law = output_mutated(cls, out, lambda u: -u, **kw)
    ok, bad = _applies(law)
    assert not ok and any(f"output {out}" in e.differs for e in bad), bad


# --- item: the region roles are proven, not trusted ----------------------------------------------------

def _sign_flip_tagged_anti_windup(cls, out_name: str, band: float, **kw):
    """``cls`` whose control output flips sign outside ``|u| <= band``, the flag tagged ``anti_windup``."""
    import casadi as ca

    class Flipped(cls):
        def define(self, b):
            out0 = b.output

            def output(name, value):
                if name == out_name:
                    flag = b.tag("aw_flip", ca.fabs(value) > band, doc="flips the sign", role="anti_windup")
                    value = ca.if_else(flag, -value, value)
                out0(name, value)

            b.output = output
            try:
                super().define(b)
            finally:
                b.output = out0

    return Flipped(**kw)


@pytest.mark.parametrize("which", ["tdesm", "gtestd", "pda", "fomr"])
def test_sign_flip_tagged_anti_windup_is_caught(which):
    import math as m
    if which == "tdesm":
        from smcgen.laws.tde_sliding_mode import TDESlidingMode as cls
        kw, out = _tdesm(u_limits=(-12.0, 12.0)), "V"
    elif which == "gtestd":
        from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import TDEANNGFOFTSMCMFIPIDC as cls
        kw, out = dict(Ts=2e-5, L=100, alpha_limits=(0.0, m.pi)), "alpha"
    elif which == "pda":
        from smcgen.laws.pda.afsta_fontsm import AFSTAFONTSM as cls
        kw, out = dict(Ts=1e-4, L=20, u_limits=(-10.0, 10.0)), "u"
    else:
        from smcgen.laws.fomr.fst_smc import FSTSMCRetuned as cls
        kw, out = dict(Ts=1e-3), "delta_f"
    law = _sign_flip_tagged_anti_windup(cls, out, 1.0, **kw)
    ok, bad = _applies(law)
    assert not ok and any("aw_flip" in e.differs for e in bad), bad
    why = " ".join(e.differs for e in law.analysis().derived["roles"] if not e.applies)
    assert "aw_flip is active" in why and "aw_flip = 0 and = 1" in why, why


def test_genuine_anti_windup_is_proved():
    from smcgen.laws.tde_sliding_mode import TDESlidingMode
    law = TDESlidingMode(1e-3, output="y", order=1, control="u", u_limits=(-12.0, 12.0))  # order 1: the integral is held
    roles = law.analysis().derived["roles"]
    assert len(roles) == 2 and all(e.applies and e.what.startswith("aw_int_e") for e in roles), roles


# --- item: the sampled law -------------------------------------------------------------------------------

def test_sampled_sat_law_matches_the_hand_computation():
    """Euler of ds/dt = -G - kappa sat(s/Delta): band G Delta/kappa for Ts kappa/Delta < 1; Ts_max = 2 Delta/(kappa + G)."""
    from smcgen.laws.tde_sliding_mode import TDESlidingMode
    law = TDESlidingMode(**_tdesm())
    (sl,) = law.analysis().sampled(law.resolve())
    assert sl.order == "Ts" and sl.holds
    assert sl.band == pytest.approx(50.0 * 0.5 / 200.0, rel=1e-6)
    assert sl.Ts_max == pytest.approx(2 * 0.5 / (200.0 + 50.0), rel=1e-6)
    slow = TDESlidingMode(**{**_tdesm(), "Ts": 5e-3})  # beyond Ts_max: the band leaves the boundary layer
    (sl5,) = slow.analysis().sampled(slow.resolve())
    assert not sl5.holds


def test_sampled_sign_law_band_is_Ts_times_gain_plus_bound():
    from smcgen.laws.tde_sliding_mode import TDESlidingMode
    law = TDESlidingMode(**_tdesm(switching="sign"))
    (sl,) = law.analysis().sampled(law.resolve())
    assert sl.band == pytest.approx(1e-3 * (200.0 + 50.0), rel=1e-6)
    assert sl.holds and sl.check().required is False and sl.check().passed


def test_sampled_sign_law_is_reused_by_content_only():
    """The one-step map is computed once per content (map, bounds, the values it reads, Ts, range); a value it
    reads changed computes it again, and a reused result is the computed one."""
    import sympy as sp
    import smcgen.core.analysis as an
    s, g = sp.symbols("s g", real=True)
    k, gmax = sp.symbols("k gmax", positive=True)
    sdot, bounded = -k * sp.sign(s) + g, [an.Bounded(g, gmax)]
    args = dict(Ts=1e-3, s_max=10.0, discretisation="explicit")
    an._SAMPLED_MEMO.clear()
    a = an.sampled_sign_law("s", sdot, s, bounded, {"k": 200.0, "gmax": 50.0}, **args)
    b = an.sampled_sign_law("s", sdot, s, bounded, {"k": 200.0, "gmax": 50.0, "unread": 1.0}, **args)
    assert b == a and b is not a and len(an._SAMPLED_MEMO) == 1
    assert a == an._sign_law_map("s", sdot, s, bounded, {"k": 200.0, "gmax": 50.0}, band_limit=10.0, **args)
    c = an.sampled_sign_law("s", sdot, s, bounded, {"k": 100.0, "gmax": 50.0}, **args)
    assert len(an._SAMPLED_MEMO) == 2 and c.band == pytest.approx(1e-3 * 150.0, rel=1e-6)
    assert a.band == pytest.approx(1e-3 * 250.0, rel=1e-6)
    d = an.sampled_sign_law("s", sdot, s, bounded, {"k": 200.0, "gmax": 50.0}, **{**args, "Ts": 2e-3})
    assert len(an._SAMPLED_MEMO) == 3 and d.band == pytest.approx(2e-3 * 250.0, rel=1e-6)


def test_sampled_twisting_band_is_of_order_Ts_squared():
    import sympy as sp
    from smcgen.core.analysis import sampled_twisting_law
    s, z = sp.symbols("s z", real=True)
    sdot = -1.5 * sp.sqrt(sp.Abs(s)) * sp.sign(s) + z
    wdot = -1.1 * sp.sign(s)
    b1 = sampled_twisting_law("s", sdot, wdot, s, z, {}, 1e-3, 1.0, 0.1, "Euler", steps=20000).band
    b2 = sampled_twisting_law("s", sdot, wdot, s, z, {}, 5e-4, 1.0, 0.1, "Euler", steps=40000).band
    assert 2.5 < b1 / b2 < 6.0  # Levant: the band scales with Ts^2 (a sign law's would halve)


def test_inspect_json_carries_the_sampled_law():
    from smcgen.pipeline.inspect import inspect_law
    for name in ("gtestd_tde_anngfoftsmc_mfipidc", "pda_afsta_fontsm", "fomr_tsmc_retuned", "fomr_fst_smc"):
        info = inspect_law(name, {})
        assert info["sampled"], name
        for sl in info["sampled"]:
            assert sl["origin"] == "derived, sampled law" and sl["band"] > 0 and sl["Ts_max"] and sl["Ts_max"] > info["Ts"]


def test_measured_band_and_the_trajectory_table_columns():
    import numpy as np
    from smcgen.core.analysis import measured_band, trajectory_table
    from smcgen.laws.tde_sliding_mode import TDESlidingMode
    s = np.array([2.0, 1.0, 0.3, -0.1, 0.05, -0.08, 0.02])
    assert measured_band(s) == pytest.approx(0.1)
    assert np.isnan(measured_band(np.array([3.0, 2.0, 1.0])))

    class Run:
        def diverged(self):
            return False

        def __getitem__(self, k):
            return s

    law = TDESlidingMode(**_tdesm())
    tab = trajectory_table("x", "t", [("scene", "law", law, Run())])
    row = next(r for r in tab.rows if r[3] is not None)
    assert tab.columns[-2].startswith("predicted band") and row[-2] == pytest.approx(0.125, rel=1e-6)
    assert row[-1] == pytest.approx(0.3)  # from the first entry into |s| <= Delta = 0.5 (the sample 0.3) on


# --- item: the plant over its declared range -------------------------------------------------------------

def test_tdesm_input_gain_over_the_plants_declared_range():
    """y'' = (1 + x^2/2) u with x declared in [-2, 2]: the gain is 1 at x0 = 0 (|1 - 1/1.2| < 1), up to 3 on the range."""
    import casadi as ca
    from smcgen.core import Param, ParamSet, Plant, Signal, positive
    from smcgen.laws.tde_sliding_mode import TDESlidingMode

    class Varying(Plant):
        """x'' = (1 + c x^2) u: an input gain that varies with the state."""
        name = "varying_gain"
        title = "varying gain"
        states = (Signal("x", "m", "position", range=(-2.0, 2.0)), Signal("v", "m/s", "speed"))
        x0 = (0.0, 0.0)
        inputs = (Signal("u", "N", "force"),)
        outputs = (Signal("x", "m", "position"),)
        params = ParamSet([Param("c", 0.5, unit="1/m^2", doc="gain variation", conditions=(positive(),))])

        def dynamics(self, x, u, d, th):
            return ca.vertcat(x.v, (1 + th.c * x.x ** 2) * u.u)

    def law(plant):
        lw = TDESlidingMode(1e-3, output="x", order=2, control="u", gains={"chi": 1.2, "lam": 5.0, "kappa": 2.0, "Delta": 0.5},
                            assume={"chi_plant": 1.0, "G_tilde_max": 0.5})
        lw.plant = plant
        return {c.name: c for c in lw.conditions(lw.resolve())}

    c = law(Varying())["tde_contraction"]
    assert not c.passed and c.value == pytest.approx(abs(1 - 3.0 / 1.2), rel=1e-9)
    assert "[1, 3]" in c.detail and "x in [-2, 2]" in c.detail
    assert "x = 1.9" in c.detail or "x = -1.9" in c.detail or "x = 2" in c.detail or "x = -2" in c.detail

    class Narrow(Varying):
        """The same plant declared over |x| <= 0.5."""
        name = "varying_gain_narrow"
        states = (Signal("x", "m", "position", range=(-0.5, 0.5)), Signal("v", "m/s", "speed"))

    ok = law(Narrow())["tde_contraction"]
    assert ok.passed and ok.value == pytest.approx(abs(1 - 1.0 / 1.2), rel=1e-9) and "[1, 1.125]" in ok.detail


# --- item: what the law cancels and what remains in the lumped term -----------------------------------------

def test_tsmc_without_the_model_compensation_rests_on_an_assumption(monkeypatch):
    import smcgen.laws.fomr.tsmc as tsmc_mod
    from smcgen.laws.fomr.dtsmc import DTSMC
    ok = DTSMC(1e-3)
    c = {c.name: c for c in ok.conditions(ok.resolve())}["reaching_channel1"]
    assert c.origin == "derived" and "cancels every term" in c.detail
    orig = tsmc_mod.model

    def no_bx(b, law, inverse):
        bx, dinv = orig(b, law, inverse)
        return 0.0 * bx, dinv  # the law no longer compensates b(X) = A X

    monkeypatch.setattr(tsmc_mod, "model", no_bx)
    bad = DTSMC(1e-3)
    c = {c.name: c for c in bad.conditions(bad.resolve())}["reaching_channel1"]
    assert c.origin == "assumption" and "uncancelled" in c.detail and "the user must supply" in c.detail
    assert "beta" in c.detail or "gamma" in c.detail  # the state-dependent remainder is named


def _tde_dropped(cls, tag_name: str, est: str, sign: float, gain, **kw):
    """``cls`` whose control tag ``tag_name`` no longer cancels the TDE estimate ``est`` (sign * est * gain(p) added)."""

    class Dropped(cls):
        def define(self, b):
            tag0, seen = b.tag, {}

            def tag(name, value, *a, **k):
                if name == tag_name and est in seen:
                    value = value + sign * seen[est] * gain(b.p)
                out = tag0(name, value, *a, **k)
                seen[name] = out
                return out

            b.tag = tag
            try:
                super().define(b)
            finally:
                b.tag = tag0

    return Dropped(**kw)


@pytest.mark.parametrize("which", ["tdesm", "gtestd", "pda"])
def test_dropped_tde_compensation_is_caught(which):
    if which == "tdesm":
        from smcgen.laws.tde_sliding_mode import TDESlidingMode
        law = _tde_dropped(TDESlidingMode, "u", "G_hat", 1.0, lambda p: 1.0 / p.chi, **_tdesm())
    elif which == "gtestd":
        from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import TDEANNGFOFTSMCMFIPIDC
        law = _tde_dropped(TDEANNGFOFTSMCMFIPIDC, "alpha", "G_hat", 1.0, lambda p: 1.0 / p.chi, Ts=2e-5, L=100)
    else:
        from smcgen.laws.pda.afsta_fontsm import AFSTAFONTSM
        law = _tde_dropped(AFSTAFONTSM, "u", "H_hat", -1.0, lambda p: 1.0, Ts=1e-4, L=20)
    ok, bad = _applies(law)
    assert not ok, which
    # the estimate is no longer cancelled: it (or the delay line it is read from) stays in ds/dt unbounded, or the form differs
    assert any(k in e.differs for e in bad for k in ("G_hat", "H_hat", "tde_", "ds/dt", "unbounded")), bad


def test_pda_tde_ratio_over_a_declared_load_range():
    from smcgen.core import Signal
    from smcgen.laws.pda.analysis import plant_facts, tde_condition
    from smcgen.models.pda import PDA

    nominal = plant_facts()
    assert nominal["M_range"] is None and "local" in tde_condition({"Mbar": 0.015}, nominal).detail

    class Loaded(PDA):
        """The PDA with its load mass declared in [0, 0.5] kg."""
        name = "pda_loaded"
        disturbances = (Signal("m_load", "kg", "load mass", range=(0.0, 0.5)), PDA.disturbances[1])

    f = plant_facts(Loaded())
    lo, hi, _, (glo, ghi) = f["M_range"]
    assert lo == pytest.approx(nominal["M_value"]) and hi > 10 * lo
    # the interval enclosure of the gain d x''/d u_a = 1/M holds every sampled value (M evaluated by another
    # path, SymPy's simplified 1/gain: equal to rounding, 1e-12), and is tight
    assert glo <= (1.0 / hi) * (1 + 1e-12) and (1.0 / lo) * (1 - 1e-12) <= ghi
    assert ghi <= (1.0 / lo) * (1 + 1e-6) and glo >= (1.0 / hi) * (1 - 1e-2)
    mbar = 1.5 * lo  # Mbar/M = 1.5 unloaded, 0.14 at full load: the loaded end is the nearer boundary (0)
    c = tde_condition({"Mbar": mbar}, f)
    assert c.passed and c.value == pytest.approx(mbar / hi) and "proved" in c.detail
    c = tde_condition({"Mbar": 2.5 * lo}, f)
    assert not c.passed and "m_load in [0, 0.5]" in c.detail
