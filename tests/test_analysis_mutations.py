"""Mutated copies of the proposed laws and of TDESlidingMode: the derived analysis must notice.

Each mutation changes the law's CasADi step (never a parameter value): sign -> tanh inside the law,
a switching gain scaled inside the graph, one Grunwald-Letnikov weight changed, a surface
coefficient changed, an adaptive rate's sign flipped.  The analysis must then report that it does
not apply (the term that differs) or derive the changed condition that is expected by hand.  The
unmutated law passes the same checks first, so a check that cannot fail would show here.
"""
import casadi as ca
import numpy as np
import pytest

from _mutations import output_mutated

import smcgen.laws.blocks.fontsm as fontsm_mod
import smcgen.laws.blocks.gl as gl_mod
import smcgen.laws.blocks.reaching as reaching_mod
import smcgen.laws.blocks.tde as tde_mod
import smcgen.laws.fomr.fst_smc as fst_mod
import smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc as ann_mod
import smcgen.laws.pda.afsta_fontsm as afsta_mod
import smcgen.laws.blocks.switching as switching_mod
import smcgen.laws.pda.common as pda_common
import smcgen.laws.tde_sliding_mode as tdesm_mod
from smcgen.core.params import ParameterError
from smcgen.core.symbolic import Vars, sig
from smcgen.laws.blocks.super_twisting import omega1 as omega1_orig
from smcgen.laws.blocks.surfaces import gfoftsm_surface
from smcgen.laws.fomr.fst_smc import FSTSMCRetuned
from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import TDEANNGFOFTSMCMFIPIDC
from smcgen.laws.pda.afsta_fontsm import AFSTAFONTSM
from smcgen.laws.tde_sliding_mode import TDESlidingMode
from smcgen.pipeline.generate import law_notes


def checks(law, assumptions=None):
    return {c.name: c for c in law.conditions(law.resolve(), assumptions)}


def scaled_inside(cls, param: str, factor: float, **kw):
    """A copy of ``cls`` whose step uses ``factor * param`` where it reads the parameter ``param``."""

    class Scaled(cls):
        def define(self, b):
            orig = b.p
            b.p = Vars({**{k: orig[k] for k in orig}, param: factor * orig[param]})
            try:
                super().define(b)
            finally:
                b.p = orig

    return Scaled(**kw)


def changed_gl_weight(monkeypatch, module, j: int = 3, rel: float = 1e-3):
    orig = gl_mod.gl_weights

    def weights(a, L):
        w = orig(a, L).copy()
        if len(w) > j:
            w[j] *= 1.0 + rel
        return w

    monkeypatch.setattr(module, "gl_weights", weights)


# --- seed 000: TDE-ANNGFOFTSMC-MFIPIDC -----------------------------------------------------------------

def ann(**options):
    return TDEANNGFOFTSMCMFIPIDC(2e-5, L=100, **options)


def test_gtestd_proposed_unmutated_applies():
    c = checks(ann())
    for k in ("closed_loop_surface", "lyapunov_derivative", "negative_definite"):
        assert c[k].applies and c[k].passed, k
    assert c["negative_definite"].bound == pytest.approx(50 / 0.02)
    assert c["lyapunov_derivative"].paper_relation == "equal"


def test_gtestd_proposed_sign_to_tanh(monkeypatch):
    monkeypatch.setattr(switching_mod, "sign", ca.tanh)
    c = checks(ann())
    assert "tanh(s)" in c["closed_loop_surface"].statement
    assert c["negative_definite"].applies is False and not c["lyapunov_derivative"].passed
    with pytest.raises(ParameterError, match="does not apply"):
        law_notes(ann())


def test_gtestd_proposed_switching_gain_scaled_in_the_graph():
    law = scaled_inside(TDEANNGFOFTSMCMFIPIDC, "kappa", 2.0, Ts=2e-5, L=100)
    c = checks(law)
    # derived from the graph: sigma_a,max < 2 kappa/eta, not the kappa/eta the parameter would suggest
    assert c["negative_definite"].applies and c["negative_definite"].bound == pytest.approx(2 * 50 / 0.02)
    assert c["negative_definite"].statement == "sigma_a,max < 2*kappa / eta"
    assert not c["lyapunov_derivative"].passed and c["lyapunov_derivative"].paper_relation == "differs"


def test_gtestd_proposed_one_gl_weight(monkeypatch):
    changed_gl_weight(monkeypatch, gl_mod)
    c = checks(ann())
    ev = [e for e in c["closed_loop_surface"].evidence if not e.applies]
    assert c["closed_loop_surface"].applies is False and "coefficient 3" in ev[0].differs


def test_gtestd_proposed_surface_coefficient(monkeypatch):
    def surface(law, b, e, aw=None, push_gain=None):  # the surface gets 1.1 eta, the equivalent law keeps eta
        p, o = b.p, law.options
        return gfoftsm_surface(b, "gfoftsm", e, 1.1 * p.eta, p.Upsilon, p.iota, p.p / p.q, o["phi"], o["L"],
                               fractional=o["fractional"], N=o["oustaloup_N"], band=o["oustaloup_band"], aw=aw, push_gain=push_gain)

    monkeypatch.setattr(ann_mod, "surface", surface)
    c = checks(ann())
    assert c["closed_loop_surface"].applies is False
    assert c["negative_definite"].applies is False


def test_gtestd_proposed_adaptive_rate_flipped(monkeypatch):
    orig = ann_mod.bspline_rbf_gain

    def flipped(*a, **k):
        gain = orig(*a, **k)
        gain.next = 2 * gain.W - gain.next  # W - Ts varsigma eta H |s|
        return gain

    monkeypatch.setattr(ann_mod, "bspline_rbf_gain", flipped)
    c = checks(ann())
    assert c["negative_definite"].applies is False and not c["lyapunov_derivative"].passed


# --- seed 001: AFSTA-FONTSM ---------------------------------------------------------------------------------

def afsta(**options):
    return AFSTAFONTSM(1e-4, L=20, **options)


def test_afsta_unmutated_applies():
    c = checks(afsta())
    for k in ("closed_loop_surface", "Q_matches_eq34", "Q_min_eig_ge_2eps", "reaching_step1"):
        assert c[k].applies and c[k].passed, k


def test_afsta_sign_to_tanh(monkeypatch):
    monkeypatch.setitem(reaching_mod.REACHING_LAWS, "fsta",
                        lambda s, w, k1, k2, k3, p: (-k1 * sig(s, 0.5) - k2 * sig(s, p) + w, -(k3 / 2.0) * ca.tanh(s)))
    c = checks(afsta())
    assert c["closed_loop_surface"].applies is False
    assert c["Q_min_eig_ge_2eps"].applies is False


def test_afsta_switching_gain_scaled_in_the_graph(monkeypatch):
    orig = reaching_mod.fsta
    monkeypatch.setitem(reaching_mod.REACHING_LAWS, "fsta", lambda s, w, k1, k2, k3, p: orig(s, w, 2.0 * k1, k2, k3, p))
    c = checks(afsta())
    assert c["Q_matches_eq34"].applies is False or not c["Q_matches_eq34"].passed
    assert c["Q_min_eig_ge_2eps"].applies is False


def test_afsta_one_gl_weight(monkeypatch):
    changed_gl_weight(monkeypatch, fontsm_mod)
    c = checks(afsta())
    assert c["closed_loop_surface"].applies is False


def test_afsta_surface_coefficient(monkeypatch):
    orig = pda_common.fontsm_surface

    def surface(b, name, e, edot, alpha1, alpha2, *a, **k):
        fo = orig(b, name, e, edot, 1.1 * alpha1, alpha2, *a, **k)
        fo.terms_sdot = alpha1 * fo.D_l1p1 + alpha2 * fo.D_l2  # alpha1 -> 1.1 alpha1 in s, not in the feed-forward
        return fo

    monkeypatch.setattr(pda_common, "fontsm_surface", surface)
    c = checks(afsta())
    assert c["closed_loop_surface"].applies is False


def test_afsta_adaptive_rate_flipped(monkeypatch):
    monkeypatch.setattr(afsta_mod, "sign", lambda x: -ca.sign(x))
    c = checks(afsta())
    ev = [e for e in c["Q_min_eig_ge_2eps"].evidence if not e.applies]
    assert c["Q_min_eig_ge_2eps"].applies is False and "k1_hat stays" in ev[0].what


# --- seed 002: FST-SMC + MFNN ---------------------------------------------------------------------------------

def fst():
    return FSTSMCRetuned(1e-3)


def test_fst_unmutated_applies():
    c = checks(fst())
    for k in ("closed_loop_surface", "eq29", "eq31_channel1", "eq31_channel2", "thm2_rates"):
        assert c[k].applies and c[k].passed, k


def test_fst_sign_to_tanh(monkeypatch):
    def omega2(b, name, s, z1, z2, a):
        return 0.5 * z1 * z1 * ca.tanh(s) + (0.5 + a) * z1 * z2 * ca.sign(s) * ca.fabs(s) ** (a - 0.5) \
            + a * z2 * z2 * ca.sign(s) * ca.fabs(s) ** (2 * a - 1)

    monkeypatch.setattr(fst_mod, "omega2", omega2)
    c = checks(fst())
    assert c["eq29"].applies is False


def test_fst_switching_gain_scaled_in_the_graph(monkeypatch):
    monkeypatch.setattr(fst_mod, "omega1", lambda b, name, s, z1, z2, a: 1.5 * omega1_orig(b, name, s, z1, z2, a))
    c = checks(fst())
    assert c["eq29"].applies is False


def test_fst_one_gl_weight(monkeypatch):
    changed_gl_weight(monkeypatch, gl_mod, j=2)
    c = checks(fst())
    assert c["closed_loop_surface"].applies is False


def test_fst_surface_coefficient(monkeypatch):
    orig = fst_mod.terminal_surface

    def terminal(b, e):
        term, xi = orig(b, e)
        return 1.1 * term, xi  # lambda -> 1.1 lambda in s, Xi keeps lambda

    monkeypatch.setattr(fst_mod, "terminal_surface", terminal)
    c = checks(fst())
    assert c["closed_loop_surface"].applies is False


def test_fst_adaptive_rate_flipped(monkeypatch):
    def flipped(b, name, s, sigma_min, omega_thr, mu1, aw=None):
        sg = b.state(name, 1, sigma_min, doc="flipped rule")
        smin = b.p[sigma_min]
        grow = ca.logic_or(sg <= smin, ca.fabs(s) >= omega_thr)
        nxt = sg + b.Ts * ca.if_else(grow, -mu1, mu1)
        if aw is None:
            b.update(name, nxt)
        else:
            aw.update(name, sg, nxt)
        return sg

    monkeypatch.setattr(fst_mod, "adaptive_sigma1", flipped)
    c = checks(fst())
    assert c["eq31_channel1"].applies is False


def test_fst_projection_box_is_read_as_inactive():
    """The MFNN's projection clamps (role projection) bound the analysed region like anti-windup holds:
    the boxed law's conditions are those of the unbounded learning law."""
    boxed, free = fst(), FSTSMCRetuned(1e-3, mfnn_box=None)
    assert sum(t.role == "projection" for t in boxed.tags) == 16 and not any(t.role == "projection" for t in free.tags)
    cb, cf = checks(boxed), checks(free)
    assert {k: (c.applies, c.passed) for k, c in cb.items()} == {k: (c.applies, c.passed) for k, c in cf.items()}
    assert cb["thm2_rates"].applies


def test_fst_projection_tagged_as_an_intermediate_breaks_the_learning_form(monkeypatch):
    """Mutation: the same clamps, but tagged as ordinary intermediates -- the analysis then reads the
    clamped update and the learning law of Theorem 2 no longer has its form."""
    import smcgen.laws.blocks.estimators as est

    def project(b, slot, nxt, lo, hi):
        out = b.tag(f"proj_{slot}", ca.logic_or(nxt > hi, nxt < lo), doc="clamp", role="intermediate")
        return ca.if_else(out, ca.fmin(ca.fmax(nxt, lo), hi), nxt)

    monkeypatch.setattr(est, "project", project)
    c = checks(fst())
    assert c["thm2_rates"].applies is False


# --- TDESlidingMode (the README's DC-motor configuration) ----------------------------------------------------------

DC = dict(name="dc_motor_smc", output="theta", order=2, control="V", unit="rad", u_limits=(-12.0, 12.0),
          gains={"chi": 1500.0, "lam": 20.0, "kappa": 200.0, "Delta": 0.5},
          assume={"chi_plant": 1250.0, "G_tilde_max": 50.0, "s0": 20.0})


def test_tdesm_unmutated():
    c = checks(TDESlidingMode(1e-3, **DC))
    assert c["reaching"].applies and c["reaching"].bound == 200.0
    assert c["discrete_boundary_layer"].value == pytest.approx(200 * 1e-3 / 0.5)


def test_tdesm_sat_to_tanh(monkeypatch):
    monkeypatch.setattr(switching_mod, "sat_linear", lambda s, D: ca.tanh(s / D))
    c = checks(TDESlidingMode(1e-3, **DC))
    assert c["reaching"].applies is False  # tanh(s/Delta) is not sign(s) outside the layer


def test_tdesm_sign_to_tanh(monkeypatch):
    monkeypatch.setattr(switching_mod, "sign", ca.tanh)
    c = checks(TDESlidingMode(1e-3, **{**DC, "switching": "sign"}))
    assert c["reaching"].applies is False


def test_tdesm_switching_gain_scaled_in_the_graph():
    law = scaled_inside(TDESlidingMode, "kappa", 1.5, Ts=1e-3, **DC)
    c = checks(law)
    assert c["reaching"].applies and c["reaching"].bound == pytest.approx(300.0)  # 1.5 kappa, derived
    assert c["discrete_boundary_layer"].value == pytest.approx(1.5 * 200 * 1e-3 / 0.5)


def test_tdesm_surface_coefficient():
    law = scaled_inside(TDESlidingMode, "lam", 1.1, Ts=1e-3, **DC)
    c = checks(law)
    assert c["surface_resolution"].value == pytest.approx(1.1 * 20 * 1e-3)  # the decay rate read off the graph


def test_tdesm_tde_delay_form(monkeypatch):
    """A TDE whose input gain differs from the law's chi is not the TDE form of the analysis."""
    orig = tde_mod.tde_estimate
    monkeypatch.setattr(tdesm_mod, "tde_estimate", lambda b, name, y, gain, d, **k: orig(b, name, y, 1.01 * gain, d, **k))
    c = checks(TDESlidingMode(1e-3, **DC))
    assert c["closed_loop_surface"].applies is False


def test_limited_law_is_analysed_within_its_limits():
    """With actuator limits the surface integral is held while u is limited (tag aw_int_e, role
    anti_windup); the analysis reads the law with every hold 0 and derives what it derives without limits."""
    base = {**DC, "order": 1}
    limited = TDESlidingMode(1e-3, **base)
    assert [t.name for t in limited.tags if t.role == "anti_windup"] == ["aw_int_e"]
    free = checks(TDESlidingMode(1e-3, **{**base, "u_limits": None}))
    held = checks(limited)
    assert free.keys() == held.keys() and held["reaching"].applies and held["reaching"].bound == 200.0
    for k in free:
        assert (held[k].applies, held[k].passed, held[k].value, held[k].bound) == \
            (free[k].applies, free[k].passed, free[k].value, free[k].bound), k


def test_mutations_leave_the_registered_laws_alone():
    """The analysis cache is keyed by the step graph: an unmutated law after the mutations still applies."""
    c = checks(ann())
    assert c["negative_definite"].applies and np.isclose(c["negative_definite"].bound, 2500.0)


# --- the matrix of classes 1 and 4: what the plant receives, what the law cancels ----------------------------------
#
# Class 1: the control the plant receives is changed after the tag the analysis reads (sign flipped, scaled, a term
# added); class 4: a term the law cancels is dropped from the law itself (control and output alike), so the lumped
# term would absorb it.  Harmless refactors of the same quantities ((v + 1) - 1, 0.5 (v + v), v * 1 commuted) change
# the graph but not its value and must leave every condition as the unmutated law has it.

_PROPOSED = {
    "gtestd": (TDEANNGFOFTSMCMFIPIDC, dict(Ts=2e-5, L=100), "alpha"),
    "pda": (AFSTAFONTSM, dict(Ts=1e-4, L=20), "u"),
    "fomr": (FSTSMCRetuned, dict(Ts=1e-3), "delta_f"),
    "tdesm": (TDESlidingMode, dict(Ts=1e-3, **DC), "V"),
}
_CAUGHT = {"flipped": lambda u: -u, "scaled": lambda u: 1.5 * u, "term added": lambda u: u + 0.25}
_HARMLESS = {"(v + 1) - 1": lambda v: (v + 1.0) - 1.0, "0.5 (v + v)": lambda v: 0.5 * (v + v), "1 * v": lambda v: 1.0 * v + 0.0 * v}


def _verdicts(law):
    from smcgen.core.analysis import checked_conditions
    return {c.name: (c.applies, c.passed) for c in checked_conditions(law, law.resolve())}


def _failing_evidence(law):
    from smcgen.core.analysis import checked_conditions
    return [e for c in checked_conditions(law, law.resolve()) for e in c.evidence if not e.applies]


@pytest.fixture(scope="module")
def unmutated():
    return {k: _verdicts(cls(**kw)) for k, (cls, kw, _) in _PROPOSED.items()}


@pytest.mark.parametrize("which", list(_PROPOSED))
@pytest.mark.parametrize("how", list(_CAUGHT))
def test_class1_output_changed_after_the_tag_is_caught(which, how):
    cls, kw, out = _PROPOSED[which]
    bad = _failing_evidence(output_mutated(cls, out, _CAUGHT[how], **kw))
    assert any(f"output {out}" in e.differs and "does not receive the analysed control" in e.differs for e in bad), bad


@pytest.mark.parametrize("which", list(_PROPOSED))
@pytest.mark.parametrize("how", list(_HARMLESS))
def test_class1_harmless_refactor_of_the_output_is_not_flagged(which, how, unmutated):
    cls, kw, out = _PROPOSED[which]
    law = output_mutated(cls, out, _HARMLESS[how], **kw)
    assert not [e for e in _failing_evidence(law) if f"output {out}" in e.differs]
    assert _verdicts(law) == unmutated[which]


class _Estimate:
    """An estimator's result whose ``estimate`` reads ``fn(estimate)`` from the ``after``-th read on (a test mutant)."""

    def __init__(self, est, fn, after):
        self._est, self._fn, self._after, self._reads = est, fn, after, 0

    def __getattr__(self, k):
        return getattr(self._est, k)

    @property
    def estimate(self):
        self._reads += 1
        return self._est.estimate if self._reads <= self._after else self._fn(self._est.estimate)


def _compensation_changed(which, fn, monkeypatch):
    """The law ``which`` whose compensation term (the TDE estimate, b(X) = A X) enters the control as ``fn(term)``."""
    cls, kw, _ = _PROPOSED[which]
    if which == "tdesm":  # tde_estimate's estimate: read 1 tags G_hat, read 2 enters u_eq
        orig = tdesm_mod.tde_estimate
        monkeypatch.setattr(tdesm_mod, "tde_estimate", lambda *a, **k: _Estimate(orig(*a, **k), fn, 1))
    elif which == "gtestd":  # tde() has tagged G_hat; every later read is the control's
        orig = ann_mod.tde
        monkeypatch.setattr(ann_mod, "tde", lambda *a, **k: _Estimate(orig(*a, **k), fn, 0))
    elif which == "fomr":  # the design model's b(X) = A X in U_eq
        orig = fst_mod.model
        monkeypatch.setattr(fst_mod, "model", lambda b, law, inverse: (lambda r: (fn(r[0]), r[1]))(orig(b, law, inverse)))
    else:  # H_hat is tagged, then the returned value enters u
        class Changed(cls):
            def define(self, b):
                tag0 = b.tag
                b.tag = lambda name, value, *a, **k: fn(tag0(name, value, *a, **k)) if name == "H_hat" else tag0(name, value, *a, **k)
                try:
                    super().define(b)
                finally:
                    b.tag = tag0

        return Changed(**kw)
    return cls(**kw)


_REACHING = {"tdesm": "reaching", "gtestd": "negative_definite", "pda": "reaching_step1", "fomr": "eq29"}


@pytest.mark.parametrize("which", list(_PROPOSED))
def test_class4_dropped_compensation_is_caught(which, monkeypatch):
    law = _compensation_changed(which, lambda v: 0.0 * v, monkeypatch)
    v = _verdicts(law)
    name = _REACHING[which]
    assert v[name] != (True, True), v  # the reaching / Lyapunov condition no longer holds on a state-independent bound
    bad = _failing_evidence(law)
    # the plant still receives the analysed control: the catch is the uncancelled term, not the output check
    assert not [e for e in bad if "does not receive the analysed control" in e.differs], bad
    assert bad
    c = checks(law)
    where = {"tdesm": "reaching", "gtestd": "negative_definite", "pda": "closed_loop_surface", "fomr": "closed_loop_surface"}[which]
    text = c[where].detail
    assert "uncancelled" in text and "the law cancels" not in text, text
    if which == "fomr":  # b(X) = A X: linear in (beta, gamma), bounded over the model's declared output ranges
        assert "Eq. (25) does not hold" in text and "beta in [-3.142, 3.142], gamma in [-20, 20]" in text, text
        assert "bounded in [-192.496, 192.496]" in text  # channel 1: 60 pi + 0.2 * 20 at the default parameters
    else:  # the estimate is left in ds/dt: no range is declared for it, so the bound is the user's to supply
        est = "H_hat" if which == "pda" else "G_hat"
        assert f"{est} not cancelled" in text and "an assumption the user must supply" in text, text
        (key,) = [k for k in c[where].assumed if "uncancelled" in k]
        assert est in key and c[where].assumed[key] == float("inf")


@pytest.mark.parametrize("which", list(_PROPOSED))
def test_class4_unmutated_law_says_what_it_cancels(which):
    cls, kw, _ = _PROPOSED[which]
    c = checks(cls(**kw))
    where = {"tdesm": "reaching", "gtestd": "negative_definite", "pda": "closed_loop_surface", "fomr": "closed_loop_surface"}[which]
    text = c[where].detail
    assert "uncancelled" not in text and not [k for k in c[where].assumed if "uncancelled" in k], text
    want = {"tdesm": "the law cancels G_hat", "gtestd": "the law cancels G_hat", "pda": "the law cancels H_hat",
            "fomr": "the law cancels every term of the design model"}[which]
    assert want in text and "assumption the user supplies" in text, text


def test_lumped_split_bounds_a_remainder_over_declared_ranges_or_names_the_assumption():
    import sympy as sp
    from smcgen.core.analysis import Bounded, lumped_split, remainder_assumption
    s, G, Gt, Gm, x, y, k = sp.symbols("s G_hat G_tilde G_tilde_max x y kappa", real=True)
    ok = lumped_split(-Gt - k * sp.sign(s), s, {"G_hat": G}, [Bounded(Gt, Gm)], [k, Gm])
    assert ok["cancelled"] == ["G_hat"] and ok["remainder"] == 0 and remainder_assumption(ok) == {}
    left = lumped_split(-Gt - k * sp.sign(s) + 3 * x ** 2 - y, s, {"G_hat": G}, [Bounded(Gt, Gm)], [k, Gm], {x: (-2.0, 1.0), y: (0.0, 1.0)})
    assert left["remainder_bound"] == pytest.approx((-1.0, 12.0), abs=1e-9)  # 3 x^2 in [0, 12], -y in [-1, 0]
    assert remainder_assumption(left) == {}
    open_ = lumped_split(-Gt - k * sp.sign(s) + 3 * x ** 2 - y, s, {"G_hat": G}, [Bounded(Gt, Gm)], [k, Gm], {x: (-2.0, 1.0)})
    assert open_["remainder_bound"] is None and "user must supply" in open_["text"]
    assert list(remainder_assumption(open_).values()) == [float("inf")]


@pytest.mark.parametrize("which", list(_PROPOSED))
@pytest.mark.parametrize("how", list(_HARMLESS))
def test_class4_harmless_refactor_of_the_compensation_is_not_flagged(which, how, monkeypatch, unmutated):
    law = _compensation_changed(which, _HARMLESS[how], monkeypatch)
    assert _verdicts(law) == unmutated[which]
