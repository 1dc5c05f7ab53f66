"""Oracles of the implicit (backward-Euler) sign and super-twisting steps: closed form vs a brute-force
solve of the backward-Euler inclusion (bisection of its monotone set-valued map)."""
import casadi as ca
import numpy as np
import pytest

from smcgen.core.params import ParameterError
from smcgen.laws.blocks.reaching import sta_inclusion
from smcgen.laws.blocks.switching import check_discretisation, implicit_sign

RNG = np.random.default_rng(22)


def _brute(a, c, d, z):
    """The s with z in a s + c sig(s)^(1/2) + d Sgn(s), by bisection of that monotone set-valued map."""
    F = lambda s: a * s + c * np.sign(s) * np.sqrt(abs(s)) + d * np.sign(s)  # noqa: E731  (single-valued for s != 0)
    if -d <= z <= d:  # 0 in F(0) - z = [-d, d] - z
        return 0.0
    lo, hi = (0.0, abs(z) / a) if z > 0 else (-abs(z) / a, 0.0)
    for _ in range(400):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if F(mid) < z else (lo, mid)
    return 0.5 * (lo + hi)


def _sym_inclusion():
    z, a, c, d = ca.SX.sym("z"), ca.SX.sym("a"), ca.SX.sym("c"), ca.SX.sym("d")
    return ca.Function("inc", [z, a, c, d], list(sta_inclusion(z, a, c, d)))


def test_sign_closed_form_solves_the_inclusion_and_matches_brute_force():
    for _ in range(300):
        s_free = RNG.normal() * 10.0 ** RNG.uniform(-4, 1)
        gT = 10.0 ** RNG.uniform(-4, 0)
        v = float(implicit_sign(ca.DM(s_free), ca.DM(gT)))
        s1 = s_free - gT * v
        assert -1.0 <= v <= 1.0
        if s1 != 0.0:  # v in Sgn(s1)
            assert abs(s1) < 1e-12 * max(1.0, abs(s_free)) or v == np.sign(s1)
        sb = _brute(1.0, 0.0, gT, s_free)  # min (s - s_free)^2/2 + gT |s|
        assert s1 == pytest.approx(sb, rel=1e-12, abs=1e-15 * max(1.0, abs(s_free)))


def test_sta_closed_form_matches_brute_force_and_the_implicit_euler_equations():
    inc = _sym_inclusion()
    for _ in range(300):
        a = 1.0 + 10.0 ** RNG.uniform(-6, 0)
        c, d = 10.0 ** RNG.uniform(-4, 0), 10.0 ** RNG.uniform(-8, -1)
        z = RNG.normal() * 10.0 ** RNG.uniform(-8, 2)
        s, sq, v = (float(x) for x in inc(z, a, c, d))
        assert s == pytest.approx(_brute(a, c, d, z), rel=1e-12, abs=1e-300)
        assert sq * sq == pytest.approx(abs(s), rel=1e-12, abs=1e-300) and np.sign(sq) == np.sign(s)
        # the equation a s + c sig(s)^(1/2) + d v = z with v in Sgn(s)
        assert a * s + c * sq + d * v == pytest.approx(z, rel=1e-12, abs=1e-15 * d)
        assert -1.0 <= v <= 1.0 and (s == 0.0 or v == np.sign(s))


def test_sta_inclusion_dead_zone_and_branch_edges():
    inc = _sym_inclusion()
    s, sq, v = (float(x) for x in inc(0.5e-3, 1.0, 0.1, 1e-3))  # |z| <= d: s = 0, v = z / d
    assert (s, sq, v) == (0.0, 0.0, 0.5)
    s, sq, v = (float(x) for x in inc(-2.0, 1.0, 0.0001, 1.0))  # r^2 + 1e-4 r = 1
    assert v == -1.0 and s == pytest.approx(-((-1e-4 + np.sqrt(1e-8 + 4.0)) / 2) ** 2, rel=1e-14)


def test_discretisation_option_error_names_value_and_condition():
    with pytest.raises(ParameterError, match=r"law: option discretisation = 'backward' violates discretisation in \('explicit', 'implicit'\)"):
        check_discretisation("law", "backward")


def _sig(x, a):
    return np.sign(x) * abs(x) ** a


@pytest.mark.parametrize("kind", ["sta", "msta1", "msta2", "fsta"])
def test_reaching_law_implicit_step_is_the_backward_euler_step(kind):
    """u_k = ds/dt at (s_(k+1), omega_(k+1)) with s_(k+1) = s_k + Ts u_k: checked against the Table-1
    right-hand side, s_(k+1) found by bisection, at random states of both branches (dead zone and outside)."""
    from smcgen.laws.pda.sta_reaching import REACHING_CLASSES

    cls = REACHING_CLASSES[kind]
    for Ts in (1e-4, 1e-2):
        law = cls(Ts, discretisation="implicit")
        g = law.params.defaults()
        k1 = g["k1"]
        ks = {"sta": 0.0, "msta1": g.get("k2", 0.0), "msta2": g.get("k2", 0.0), "fsta": 0.0}[kind]
        kw = {"sta": g.get("k2"), "msta1": g.get("k3"), "msta2": g.get("k3"), "fsta": g.get("k3", 0.0) / 2.0}[kind]
        k4 = g.get("k4", 0.0) if kind == "msta2" else 0.0
        for s_k, w_k in [(4.0, 1.0), (-0.3, 2.0), (1e-9, 0.0), (0.5 * Ts * Ts * kw, 0.0), (-2.0 * Ts * Ts * kw, 1e-6)]:
            f = -g["k2"] * _sig(s_k, g["p"]) if kind == "fsta" else 0.0  # FSTA's sig(s)^p term: explicit at k
            inst = law.instance()
            inst.z[0] = w_k  # the one state slot: omega
            out = inst.step(s=s_k, s_ref=0.0)
            u = out["u"]
            w1 = float(inst.z[0])
            s1 = _brute(1.0 + Ts * ks + Ts * Ts * k4, Ts * k1, Ts * Ts * kw, s_k + Ts * (w_k + f))
            assert s_k + Ts * u == pytest.approx(s1, rel=1e-9, abs=1e-12 * max(1.0, abs(s_k)))
            v = (w_k - w1) / Ts / kw - k4 * s1 / kw  # omega_(k+1) = omega_k - Ts (kw v + k4 s_(k+1))
            assert -1.0 - 1e-9 <= v <= 1.0 + 1e-9 and (abs(s1) < 1e-300 or v == pytest.approx(np.sign(s1), abs=1e-9))
            assert u == pytest.approx(-k1 * _sig(s1, 0.5) - ks * s1 + w1 + f, rel=1e-9, abs=1e-9)


def test_explicit_is_the_default_and_header_does_not_list_it():
    from smcgen.laws.pda.sta_reaching import STAReaching

    law = STAReaching(1e-4)
    assert law.options["discretisation"] == "explicit"
    assert "discretisation" not in [r[0] for r in law.option_descriptions()]
    assert "discretisation" in [r[0] for r in STAReaching(1e-4, discretisation="implicit").option_descriptions()]
    with pytest.raises(ParameterError, match=r"option discretisation = 'Implicit' violates"):
        STAReaching(1e-4, discretisation="Implicit")


def _motor(discretisation, switching):
    from smcgen.laws.tde_sliding_mode import TDESlidingMode
    from pathlib import Path

    from smcgen.pipeline.user import load_case

    case = load_case(Path(__file__).resolve().parents[1] / "examples" / "dc_motor.py")
    base = case.law("dc_motor_smc")
    law = TDESlidingMode(base.Ts, name="dc_motor_smc_implicit", gains=base.params.defaults(), assume=base.assumptions.defaults(),
                         input_ranges=base._range_overrides,
                         **{**base.options, "discretisation": discretisation, "switching": switching})
    return case, case.with_plant(law)


@pytest.mark.parametrize("switching", ["sign", "sat"])
def test_tde_sliding_mode_implicit_conditions_derive_from_its_graph(switching):
    """The implicit layer's width, its sampled slope and the residual band come from the law's graph:
    sign: q = Ts kappa / (Ts kappa) = 1 (one-step), band G_tilde_max Ts; sat: q = Ts kappa / (Delta + Ts kappa)."""
    _, law = _motor("implicit", switching)
    v = law.params.defaults()
    res = {c.name: c for c in law.conditions(v)}
    Ts, kappa, Delta, gmax = law.Ts, v["kappa"], v["Delta"], law.assumptions.defaults()["G_tilde_max"]
    width = Ts * kappa + (Delta if switching == "sat" else 0.0)
    assert res["discrete_boundary_layer"].passed
    assert res["discrete_boundary_layer"].value == pytest.approx(Ts * kappa / width, rel=1e-12)
    assert res["ultimate_bound"].value == pytest.approx(gmax * width / kappa / v["lam"], rel=1e-12)
    assert res["reaching"].passed and res["reaching"].bound == pytest.approx(kappa)
    assert law.analysis().reaching(v).layer == [pytest.approx(width, rel=1e-12)]


@pytest.mark.parametrize("switching", ["sign", "sat"])
def test_tde_sliding_mode_implicit_c_is_bit_identical_to_its_reference(switching):
    """The README motor's law, implicit, on both of its scenes over their whole horizon."""
    from smcgen.pipeline.verify import verify_loop

    case, law = _motor("implicit", switching)
    for sc in case.scenarios():
        cl = sc.make(law)
        d = verify_loop(cl, tol=0.0)
        assert d["passed"] and d["max_rel_dx"] == 0.0 and d["max_rel_du"] == 0.0 and d["compared_samples"] == cl.N, (sc.key, d)
    sw = np.clip(cl.run_reference()["s"] / (law.Ts * law.params.defaults()["kappa"]), -1.0, 1.0)
    assert np.max(np.abs(sw)) > 0  # the switching term acts in this run


def test_fst_smc_channel_implicit_step_solves_its_inclusion():
    """implicit_switching: s_k + Ts sw = s_(k+1), with s_(k+1) the bisection solution of its inclusion and
    Omega2's sign part in Sgn(s_(k+1))."""
    from smcgen.laws.blocks.super_twisting import implicit_switching

    class _B:
        Ts = 1e-3

        def tag(self, name, v, **kw):
            return v

    x = ca.SX.sym("x", 7)
    sw, o1, o2, I_k = implicit_switching(_B(), "c", x[0], x[1], x[2], x[3], x[4], x[5], x[6])
    f = ca.Function("f", [x], [sw, o2, I_k])
    h = 1e-3
    for s_k, I_prev in [(0.2, 0.0), (-1e-4, 0.3), (1e-9, -2e-6), (0.0, 0.0), (-0.05, -1.0)]:
        z1, z2, al, s1g, s2g = 1.0, 1.0, 0.9, 0.18, 1.0 + 0.0025 + 0.18 * 0.05
        sw_v, o2_v, I_v = (float(v) for v in f([s_k, I_prev, z1, z2, al, s1g, s2g]))
        rest = (0.5 + al) * z1 * z2 * _sig(s_k, al - 0.5) + al * z2 * z2 * _sig(s_k, 2 * al - 1)
        zz = s_k + h * (-s2g * I_prev - s1g * z2 * _sig(s_k, al) - h * s2g * rest)
        s1 = _brute(1.0, h * s1g * z1, h * h * s2g * 0.5 * z1 * z1, zz)
        assert s_k + h * sw_v == pytest.approx(s1, rel=1e-9, abs=1e-15)
        v = (o2_v - rest) / (0.5 * z1 * z1)
        assert -1.0 - 1e-12 <= v <= 1.0 + 1e-12 and (s1 == 0.0 or v == pytest.approx(np.sign(s1)))
        assert I_v == pytest.approx(I_prev + h * o2_v, rel=1e-15, abs=1e-300)


def test_fst_smc_implicit_c_is_bit_identical_to_its_reference():
    from smcgen.pipeline.registry import get_case
    from smcgen.pipeline.verify import verify_one

    case = get_case("fomr")
    r = verify_one(case, case.scenario("case2_implicit"), "fomr_fst_smc_implicit", horizon=2.0, tol=0.0)
    assert r["passed"] and r["bit_identical"] and r["samples"] == 2000, r


# --- mutations of the implicit TDESlidingMode: the derived analysis must notice -----------------------------------

DC = dict(name="dc_motor_smc", output="theta", order=2, control="V", unit="rad", u_limits=(-12.0, 12.0),
          gains={"chi": 1500.0, "lam": 20.0, "kappa": 200.0, "Delta": 0.5},
          assume={"chi_plant": 1250.0, "G_tilde_max": 50.0, "s0": 20.0}, switching="sign", discretisation="implicit")


def _checks(law):
    return {c.name: c for c in law.conditions(law.resolve())}


def test_implicit_unmutated_derives_the_one_step_layer():
    from smcgen.laws.tde_sliding_mode import TDESlidingMode

    c = _checks(TDESlidingMode(1e-3, **DC))
    assert c["reaching"].applies and c["reaching"].bound == pytest.approx(200.0)
    assert c["discrete_boundary_layer"].value == pytest.approx(1.0)
    assert c["ultimate_bound"].value == pytest.approx(50.0 * 1e-3 / 20.0)
    # s(0) = 20, layer Ts kappa = 0.2, Ts (kappa - G_tilde_max) = 0.15 per sample
    assert c["finite_step_reaching"].value == float(int((20.0 - 0.2) / 0.15) + 2)


def test_implicit_finite_step_reaching_holds_on_the_derived_model():
    """On the derived one-step model s_(k+1) = s_k - Ts kappa sw_k - Ts G_tilde (|G_tilde| <= G_tilde_max) the
    band |s| <= Ts G_tilde_max is reached within the derived number of samples, for the worst-case disturbance."""
    from smcgen.laws.tde_sliding_mode import TDESlidingMode

    law = TDESlidingMode(1e-3, **DC)
    c = _checks(law)
    Ts, kappa, gmax, s = 1e-3, 200.0, 50.0, 20.0
    k = 0
    while abs(s) > Ts * gmax * (1 + 1e-12):
        sw = min(max(s / (Ts * kappa), -1.0), 1.0)
        s = s - Ts * kappa * sw + Ts * gmax * np.sign(s)  # the disturbance pushes away from 0
        k += 1
        assert k < 10**6
    assert k <= c["finite_step_reaching"].value


def test_implicit_layer_gain_doubled_in_the_graph(monkeypatch):
    import smcgen.laws.blocks.switching as switching_mod
    from smcgen.laws.tde_sliding_mode import TDESlidingMode

    orig = switching_mod.implicit_sign
    monkeypatch.setattr(switching_mod, "implicit_sign", lambda s, g, D=None: orig(s, 2.0 * g, D))
    c = _checks(TDESlidingMode(1e-3, **DC))
    assert c["discrete_boundary_layer"].value == pytest.approx(0.5)  # read off the graph, not assumed
    assert c["ultimate_bound"].value == pytest.approx(2 * 50.0 * 1e-3 / 20.0)


@pytest.mark.parametrize("mutant", [lambda s, g, D=None: ca.tanh(s / g), lambda s, g, D=None: s / g])
def test_implicit_layer_without_the_projection_is_not_the_sign_outside(monkeypatch, mutant):
    import smcgen.laws.blocks.switching as switching_mod
    from smcgen.laws.tde_sliding_mode import TDESlidingMode

    monkeypatch.setattr(switching_mod, "implicit_sign", mutant)
    c = _checks(TDESlidingMode(1e-3, **DC))
    assert c["reaching"].applies is False


def test_implicit_switching_gain_scaled_in_the_graph():
    from smcgen.core.symbolic import Vars
    from smcgen.laws.tde_sliding_mode import TDESlidingMode

    class Scaled(TDESlidingMode):
        def define(self, b):
            orig = b.p
            b.p = Vars({**{k: orig[k] for k in orig}, "kappa": 1.5 * orig["kappa"]})
            try:
                super().define(b)
            finally:
                b.p = orig

    c = _checks(Scaled(1e-3, **DC))
    assert c["reaching"].applies and c["reaching"].bound == pytest.approx(300.0)  # 1.5 kappa, derived
    assert c["discrete_boundary_layer"].value == pytest.approx(1.0)  # the layer scales with it: still one step


@pytest.mark.parametrize("kind", ["sta", "msta2", "fsta"])
def test_reaching_law_tde_one_step_adds_the_delay_estimate(kind):
    """one_step = "tde": the second step's model is s_(k+1) = s_k + Ts (u_k + xi_hat), xi_hat = (s_k - s_(k-1))/Ts - u_(k-1)."""
    from smcgen.laws.pda.sta_reaching import REACHING_CLASSES

    Ts = 1e-4
    law = REACHING_CLASSES[kind](Ts, discretisation="implicit", one_step="tde")
    g = law.params.defaults()
    k1 = g["k1"]
    ks = g["k2"] if kind == "msta2" else 0.0
    kw = {"sta": g["k2"], "msta2": g.get("k3", 0.0), "fsta": g.get("k3", 0.0) / 2.0}[kind]
    k4 = g.get("k4", 0.0) if kind == "msta2" else 0.0
    inst = law.instance()
    s0 = 0.3
    u0 = inst.step(s=s0, s_ref=0.0)["u"]
    s1 = s0 + Ts * (u0 + 3.0)  # a plant ds/dt = u + 3
    out = inst.step(s=s1, s_ref=0.0)
    xi_hat = (s1 - s0) / Ts - u0
    assert xi_hat == pytest.approx(3.0, rel=1e-6)  # the estimate acts in this check
    f = -g["k2"] * _sig(s1, g["p"]) if kind == "fsta" else 0.0
    w_1 = out["omega"]
    s2 = _brute(1.0 + Ts * ks + Ts * Ts * k4, Ts * k1, Ts * Ts * kw, s1 + Ts * (w_1 + f + xi_hat))
    assert s1 + Ts * (out["u"] + xi_hat) == pytest.approx(s2, rel=1e-9)
    nominal = REACHING_CLASSES[kind](Ts, discretisation="implicit", one_step="nominal").instance()
    nominal.step(s=s0, s_ref=0.0)
    assert nominal.step(s=s1, s_ref=0.0)["u"] != pytest.approx(out["u"], rel=1e-6)  # the estimate changes the step


# --- derived conditions of the implicit reaching laws (laws/pda/implicit_analysis.py) and their mutations ---------

@pytest.mark.parametrize("kind", ["sta", "msta1", "msta2", "fsta"])
@pytest.mark.parametrize("one_step", ["tde", "nominal"])
def test_implicit_reaching_conditions_derive_from_the_step(kind, one_step):
    from smcgen.laws.pda.sta_reaching import REACHING_CLASSES

    law = REACHING_CLASSES[kind](1e-4, discretisation="implicit", one_step=one_step)
    c = {r.name: r for r in law.conditions(law.resolve())}
    assert c["one_step_reaching"].applies and c["one_step_reaching"].passed
    assert 0 < c["one_step_reaching"].value <= c["one_step_reaching"].bound
    band = c["residual_band"].value
    assert band == pytest.approx(1e-8 * 3.0 if one_step == "tde" else 1e-4 * 3.0)
    assert REACHING_CLASSES[kind](1e-4).conditions(law.resolve()) == []  # the explicit form states none, as before


@pytest.mark.parametrize("mutant", ["dead_zone", "sqrt_gain", "drift"])
def test_implicit_reaching_mutations_are_caught(monkeypatch, mutant):
    import smcgen.laws.blocks.reaching as reaching_mod
    from smcgen.laws.pda.sta_reaching import MSTA2Reaching

    orig = reaching_mod.sta_inclusion
    if mutant == "dead_zone":
        monkeypatch.setattr(reaching_mod, "sta_inclusion", lambda z, a, c, d: orig(z, a, c, 1.5 * d))
    elif mutant == "sqrt_gain":
        monkeypatch.setattr(reaching_mod, "sta_inclusion", lambda z, a, c, d: orig(z, a, 0.9 * c, d))
    else:  # the one-step model without the delay estimate while the law says tde
        import smcgen.laws.pda.sta_reaching as sr

        step = reaching_mod.implicit_reaching
        monkeypatch.setattr(sr, "implicit_reaching", lambda b, kind, s, w, *g, drift=0.0: step(b, kind, s, w, *g))
    law = MSTA2Reaching(1e-4, discretisation="implicit")
    c = {r.name: r for r in law.conditions(law.resolve())}
    assert c["one_step_reaching"].applies is False


def test_implicit_reaching_band_holds_along_the_section3_scene():
    from smcgen.cbuild.compiled import run_c
    from smcgen.pipeline.registry import get_case

    case = get_case("pda")
    law = case.law("pda_msta2_reaching_implicit")
    band = {r.name: r for r in law.conditions(law.resolve())}["residual_band"].value
    r = run_c(case.scenario("reach_s0_10_implicit").make(law))
    s = r["s"]
    assert np.max(np.abs(s[len(s) // 2:])) <= band


# --- the seed-000 proposed law with the implicit sign: its certificate is derived from its graph -----------------

def _proposed_implicit():
    from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import TDEANNGFOFTSMCMFIPIDC

    return TDEANNGFOFTSMCMFIPIDC(2e-5, name="gtestd_proposed_implicit_probe", discretisation="implicit")


def test_proposed_implicit_certificate_is_derived():
    """Outside the layer Ts (kappa + eta g0_hat) read off the graph the implicit sign is sign(s) (g0_hat >= 0 shown
    from W0 >= 0, the derived adaptation and H >= 0), so Eq. (55) holds there; inside, one sample maps s to
    -Ts eta G_tilde (derived slope -1/Ts: -Ts d(ds/dt)/ds = 1)."""
    law = _proposed_implicit()
    d = law.analysis().derived
    imp = d["implicit"]
    assert imp["ev_sw"].applies and imp["ev_nonneg"].applies
    assert "kappa" in str(imp["layer"]) and "g0_hat" in str(imp["layer"])
    c = _checks(law)
    assert c["negative_definite"].passed and c["lyapunov_derivative"].passed
    assert c["discrete_boundary_layer"].passed and c["discrete_boundary_layer"].value == pytest.approx(1.0)
    assert "implicit layer" in c["lyapunov_derivative"].paper_relation


def test_proposed_implicit_gain_doubled_in_the_graph(monkeypatch):
    import smcgen.laws.blocks.switching as switching_mod

    orig = switching_mod.implicit_sign
    monkeypatch.setattr(switching_mod, "implicit_sign", lambda s, g, D=None: orig(s, 2.0 * g, D))
    c = _checks(_proposed_implicit())
    assert c["discrete_boundary_layer"].value == pytest.approx(0.5)  # the layer read off the graph, not the law's claim


@pytest.mark.parametrize("mutant", [lambda s, g, D=None: ca.tanh(s / g), lambda s, g, D=None: s / g])
def test_proposed_implicit_without_the_projection_loses_its_certificate(monkeypatch, mutant):
    import smcgen.laws.blocks.switching as switching_mod

    monkeypatch.setattr(switching_mod, "implicit_sign", mutant)
    c = _checks(_proposed_implicit())
    assert not c["negative_definite"].passed and not c["discrete_boundary_layer"].passed


# --- AFSTA-FONTSM with the implicit FSTA step: its certificate is derived from its graph -------------------------

def _afsta_implicit():
    from smcgen.laws.pda.afsta_fontsm import AFSTAFONTSM

    return AFSTAFONTSM(1e-4, name="pda_afsta_implicit_probe", discretisation="implicit")


AFSTA_IMPLICIT = ("one_step_reaching", "implicit_dead_zone_holds", "residual_band", "finite_step_reaching")


def test_afsta_implicit_certificate_is_derived():
    """The derived ds/dt is the backward-Euler FSTA step (1000 sampled states against a bisection of the inclusion),
    Eq. (8) at (s_(k+1), omega_(k+1)) outside the dead zone, which the step maps onto s = 0; iterated with the plant
    ds/dt = R + xi it reaches the band Ts xi_max and stays there."""
    law = _afsta_implicit()
    c = _checks(law)
    for n in AFSTA_IMPLICIT:
        assert c[n].passed and c[n].origin == "derived", n
    assert c["implicit_dead_zone_holds"].required and not c["residual_band"].required
    assert 0.5 < c["one_step_reaching"].value <= 1.0  # the dead zone is read off the step, not assumed
    assert c["residual_band"].value <= 1e-4 * law.assumptions.defaults()["xi_max"]
    ev = c["one_step_reaching"].evidence
    assert any(e.how == "sampled" and e.points >= 1000 and e.applies for e in ev)
    xi_bounds = [b for b in law.analysis().bounds(law.resolve()) if "implicit_dead_zone_holds" in b.used_by]
    assert [b.value for b in xi_bounds] == [law.assumptions.defaults()["xi_max"]]  # measured along the runs
    k3_half = c["implicit_dead_zone_holds"].bound  # a disturbance rate above k3_hat/2 breaks the dead zone
    worse = {x.name: x for x in law.conditions(law.resolve(), {"L": 1.5 * k3_half})}
    assert not worse["implicit_dead_zone_holds"].passed and worse["one_step_reaching"].passed


def test_afsta_explicit_has_no_implicit_conditions():
    from smcgen.laws.pda.afsta_fontsm import AFSTAFONTSM

    law = AFSTAFONTSM(1e-4, name="pda_afsta_explicit_probe")
    assert not set(AFSTA_IMPLICIT) & set(_checks(law))
    assert not [b for b in law.analysis().bounds(law.resolve()) if "implicit" in b.used_by]


@pytest.mark.parametrize("mutant", [
    lambda orig: (lambda z, a, c, d: orig(z, a, c, 2.0 * d)),  # a doubled sign gain inside the implicit step
    lambda orig: (lambda z, a, c, d: orig(z, a, 1.5 * c, d)),  # a scaled k1_hat inside the implicit step
    lambda orig: (lambda z, a, c, d: orig(z, a, c, d)[:2] + (ca.tanh(z / d),)),  # tanh in place of the projection
    lambda orig: (lambda z, a, c, d: orig(z, a, c, d)[:2] + (z / d,)),  # the projection removed
    lambda orig: (lambda z, a, c, d: orig(z, 2.0 * a, c, d)),  # a wrong one-step model
], ids=["sign_gain", "k1_gain", "tanh", "unclipped", "one_step_model"])
def test_afsta_implicit_mutants_lose_the_certificate(monkeypatch, mutant):
    import smcgen.laws.blocks.reaching as reaching_mod

    monkeypatch.setattr(reaching_mod, "sta_inclusion", mutant(reaching_mod.sta_inclusion))
    c = _checks(_afsta_implicit())
    assert not c["one_step_reaching"].passed and not c["implicit_dead_zone_holds"].passed


# --- FST-SMC with the implicit super-twisting core: the one-step form and its band, read off its graph -----------

def _fst_implicit_facts(values=None):
    """The derived switching terms of the implicit FST-SMC (its graph's Omega1, int Omega2, sigma2) and the checks on them
    (laws/fomr/analysis.py), without the full closed-loop analysis of the MFNN law."""
    import types

    from smcgen.core.analysis import StepGraph
    from smcgen.laws.fomr import analysis as fa
    from smcgen.laws.fomr.fst_smc import FSTSMCRetuned

    law = FSTSMCRetuned(1e-3, name="fomr_fst_implicit_probe", discretisation="implicit")
    an = types.SimpleNamespace(law=law, derived={"implicit": fa._fst_implicit(StepGraph(law), law)})
    v = law.resolve() if values is None else values
    return fa, an, v


def test_fst_implicit_one_step_form_and_band_are_derived():
    """Per channel the graph's sw is the backward-Euler step of Eqs. (20)-(22) (1000 sampled states against a bisection
    of the inclusion), with a dead zone read off the step; iterated with ds/dt = sw + g it stays within Ts g_max."""
    fa, an, v = _fst_implicit_facts()
    a = fa.ASSUMPTIONS.resolve("FST-SMC assumptions")
    for i in range(2):
        evs, facts = fa.implicit_fst_one_step(an, v, i)
        assert all(e.applies for e in evs) and evs[0].points >= 1000
        assert facts["inside"] > 100 and facts["outside"] > 100 and 0.5 < facts["zone"] <= 1.0
        run = fa.implicit_fst_run(an, v, a, i)
        assert run["steps"] < 20000 and run["band"] <= run["bound"] == pytest.approx(1e-3 * a[f"g_max_{i + 1}"])
        sg2 = v["P"] + v["Q"] ** 2 + (v[f"sigma_min_{i + 1}"] - 1e-3 * v[f"mu1_{i + 1}"]) * v["Q"]
        push, below = fa.fst_dead_zone_push(v, a, i, 1e-3)
        assert below and push < sg2 * v["zeta1"] ** 2 / 2  # the dead zone holds at the assumed bounds
        push, _ = fa.fst_dead_zone_push(v, {**a, f"g_rate_{i + 1}": 1.0}, i, 1e-3)
        assert push > sg2 * v["zeta1"] ** 2 / 2  # and not at a disturbance rate above sigma2 zeta1^2 / 2
        assert not fa.fst_dead_zone_push(v, {**a, f"g_max_{i + 1}": 10.0}, i, 1e-3)[1]  # Ts g_max above omega1


@pytest.mark.parametrize("mutant", [
    lambda orig: (lambda z, a, c, d: orig(z, a, c, 2.0 * d)),  # a doubled sign gain inside the implicit step
    lambda orig: (lambda z, a, c, d: orig(z, a, c, d)[:2] + (ca.tanh(z / d),)),  # tanh in place of the projection
    lambda orig: (lambda z, a, c, d: orig(z, a, c, d)[:2] + (z / d,)),  # the projection removed
    lambda orig: (lambda z, a, c, d: orig(1.5 * z, a, c, d)),  # a wrong one-step model
], ids=["sign_gain", "tanh", "unclipped", "one_step_model"])
def test_fst_implicit_mutants_lose_the_one_step_form(monkeypatch, mutant):
    import smcgen.laws.blocks.super_twisting as st_mod

    monkeypatch.setattr(st_mod, "sta_inclusion", mutant(st_mod.sta_inclusion))
    fa, an, v = _fst_implicit_facts()
    assert not any(fa.implicit_fst_one_step(an, v, i, points=300)[0][0].applies for i in range(2))
