"""Region roles proved and plant quantities bounded over the declared ranges (docs/equations.md#sall-analysis-round-two).

* A ``projection`` tag must be 0 whenever its learned quantity is inside its declared box: a
  projection that clamps to half its declared box is caught on each proposed law and on
  TDESlidingMode (naming the tag); a projection that clamps to exactly its box is proved and
  changes no verdict.
* The seed-000 TDE ratio is bounded over the plant's declared ranges (the output range of T1, R
  over [R_min, R_max]); a plant whose input gain changes sign inside that range fails with the
  worst point named, the bundled plants pass.
* The seed-002 decoupling determinant is proved nonzero over the declared ranges of the design
  model's states; a model whose determinant vanishes inside them fails with the point named.
"""

import math

import casadi as ca
import pytest

from smcgen.core.analysis import StepGraph, checked_conditions, role_evidence


def _applies(law):
    checks = checked_conditions(law, law.resolve())
    bad = [e for c in checks for e in c.evidence if not e.applies]
    return all(c.applies is not False for c in checks), bad


def _project(b, slot, nxt, lo, hi, scale=1.0):
    """A projection tagged with the box ``[lo, hi]`` that clamps to ``scale`` times it."""
    a, c = lo * scale, hi * scale
    out = b.tag(f"proj_{slot}", ca.logic_or(nxt > c, nxt < a), doc=f"{slot} projected", role="projection", box=(nxt, lo, hi))
    return ca.if_else(out, ca.fmin(ca.fmax(nxt, a), c), nxt)


def _projected(cls, slot: str, lo: float, hi: float, scale: float, **kw):
    """``cls`` whose update of ``slot`` goes through :func:`_project` (box ``[lo, hi]``, clamp ``scale`` x box)."""

    class Projected(cls):
        def define(self, b):
            up0 = b.update
            b.update = lambda name, value: up0(name, _project(b, name, value, lo, hi, scale) if name == slot else value)
            try:
                super().define(b)
            finally:
                b.update = up0

    return Projected(**kw)


def _tdesm(**kw):
    return dict(Ts=1e-3, output="theta", order=2, control="V", gains={"chi": 1500.0, "lam": 20.0, "kappa": 200.0, "Delta": 0.5},
                assume={"chi_plant": 1250.0, "G_tilde_max": 50.0}, **kw)


def _law_of(which):
    if which == "tdesm":
        from smcgen.laws.tde_sliding_mode import TDESlidingMode
        return TDESlidingMode, _tdesm(), "y_prev", (-10.0, 10.0)
    if which == "gtestd":
        from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import TDEANNGFOFTSMCMFIPIDC
        return TDEANNGFOFTSMCMFIPIDC, dict(Ts=2e-5, L=100), "W_hat", (-100.0, 100.0)
    if which == "pda":
        from smcgen.laws.pda.afsta_fontsm import AFSTAFONTSM
        return AFSTAFONTSM, dict(Ts=1e-4, L=20), "k1_hat", (-1000.0, 1000.0)
    from smcgen.laws.fomr.fst_smc import FSTSMCRetuned
    return FSTSMCRetuned, dict(Ts=1e-3), "int_Omega2_1", (-10.0, 10.0)


@pytest.mark.parametrize("which", ["tdesm", "gtestd", "pda", "fomr"])
def test_projection_active_inside_its_box_is_caught(which):
    cls, kw, slot, (lo, hi) = _law_of(which)
    law = _projected(cls, slot, lo, hi, 0.5, **kw)
    ok, bad = _applies(law)
    assert not ok and any(f"proj_{slot} is active" in e.differs for e in bad), bad
    roles = {e.what.split()[0]: e for e in law.analysis().derived["roles"] if "declared box" in e.what}
    assert not roles[f"proj_{slot}"].applies and "inside its box" in roles[f"proj_{slot}"].differs


@pytest.mark.parametrize("which", ["tdesm", "gtestd", "pda", "fomr"])
def test_projection_onto_its_own_box_is_proved(which):
    cls, kw, slot, (lo, hi) = _law_of(which)
    law = _projected(cls, slot, lo, hi, 1.0, **kw)
    ev = [e for e in role_evidence(StepGraph(law)) if e.what.startswith(f"proj_{slot} ")]
    assert len(ev) == 2 and all(e.applies for e in ev), ev
    assert ev[0].how == "interval" and ev[0].points >= 1000
    assert _applies(law)[0] == _applies(cls(**kw))[0]  # the proved projection changes no verdict


def test_fst_smc_mfnn_box_projections_are_proved_and_a_half_box_clamp_is_caught(monkeypatch):
    from smcgen.laws.blocks import estimators
    from smcgen.laws.fomr.fst_smc import FSTSMCRetuned

    law = FSTSMCRetuned(Ts=1e-3)
    assert law.options["mfnn_box"] is not None
    proj = [e for e in role_evidence(StepGraph(law)) if "declared box" in e.what]
    assert len(proj) == 16 and all(e.applies and e.how == "interval" for e in proj), proj
    monkeypatch.setattr(estimators, "project", lambda b, slot, nxt, lo, hi: _project(b, slot, nxt, lo, hi, 0.5))
    law = FSTSMCRetuned(Ts=1e-3)
    bad = [e for e in role_evidence(StepGraph(law)) if "declared box" in e.what and not e.applies]
    assert len(bad) == 16 and "proj_mfnn_w is active" in bad[0].differs, bad


def test_projection_without_a_box_is_not_trusted():
    from smcgen.core import Law, Signal

    class Boxed(Law):
        inputs, outputs = (Signal("g"),), (Signal("w"),)

        def define(self, b):
            w = b.state("w", doc="a learned weight")
            nxt = w + b.Ts * b.inp.g
            flag = b.tag("proj_w", ca.logic_or(nxt > 1.0, nxt < -1.0), role="projection")
            b.update("w", ca.if_else(flag, ca.fmin(ca.fmax(nxt, -1.0), 1.0), nxt))
            b.output("w", w)

    (ev,) = [e for e in role_evidence(StepGraph(Boxed(Ts=0.5))) if "declared box" in e.what]
    assert not ev.applies and "declares no box" in ev.differs


# --- the seed-000 TDE ratio over the plant's declared ranges ------------------------------------------------

def _gtestd_conditions(plant):
    from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import TDEANNGFOFTSMCMFIPIDC

    law = TDEANNGFOFTSMCMFIPIDC(Ts=2e-5, L=100)
    law.plant = plant
    return {c.name: c for c in checked_conditions(law, law.resolve())}


def test_bundled_gtestd_plants_pass_the_tde_ratio_over_their_ranges():
    from smcgen.models.gtestd import GTESTD, GTESTDTemperatureResistance

    for plant, state in ((GTESTD(), "declared range of the output T1"), (GTESTDTemperatureResistance(), "declared range of the state T1")):
        c = _gtestd_conditions(plant)["tde_gain_ratio"]
        assert c.passed and "proved on the whole box by interval arithmetic" in c.detail, c.detail
        assert state in c.detail and "R in [3.08, 6.5]" in c.detail and "worst point" in c.detail
        assert 0.0 < c.value < 0.0143  # chi_true / chi = 28.4 / 2000 at R_min = 3.08, smaller at larger R


def test_gain_sign_change_inside_the_declared_range_fails_at_its_worst_point():
    """P(alpha) scaled by (1 - T1/1000): the input gain changes sign at T1 = 1000 K, inside [0, 4000] K."""
    from smcgen.models.gtestd import GTESTD

    class Flipping(GTESTD):
        name = "gtestd_flipping"

        def dynamics(self, x, u, d, th):
            P = (th.U_I**2 / d.R) * (ca.sin(2.0 * u.alpha) / (2.0 * math.pi) + (math.pi - u.alpha) / math.pi)
            P = P * (1.0 - x.T1 / 1000.0)
            return (P - th.A * th.eps * th.sigma * th.F * x.T1**4) / (th.c * th.m + th.A * th.beta + th.lam)

    c = _gtestd_conditions(Flipping())["tde_gain_ratio"]
    assert not c.passed and c.value < 0.0 and "changes sign" in c.detail, c.detail
    worst_T1 = float(c.detail.split("worst point T1 = ")[1].split(",")[0])
    assert worst_T1 > 1000.0  # the ratio is negative beyond the sign change, most so at the top of the range
    # at x0 (289 K) the one-point evaluation would have passed: the range is what fails it
    assert 0.0 < GTESTD.true_input_gain() * (1.0 - 289.1 / 1000.0) / -2000.0 < 2.0


def test_plant_without_ranges_or_disturbance_is_local():
    from smcgen.core import Param, ParamSet, Plant, Signal, positive
    from smcgen.laws.gtestd.analysis import tde_ratio_condition

    class Lamp(Plant):
        name = "lamp"
        states = (Signal("T1", "K", "temperature"),)
        x0 = (300.0,)
        inputs = (Signal("alpha", "rad", "firing angle"),)
        disturbances = ()
        d_nominal = ()
        outputs = (Signal("T1", "K", "temperature"),)
        params = ParamSet([Param("k", 30.0, unit="K/(s rad)", doc="gain", symbol="k", eq="-", conditions=(positive(),))])

        def dynamics(self, x, u, d, th):
            return -th.k * u.alpha - 0.01 * (x.T1 - 300.0)

    c = tde_ratio_condition(-2000.0, 3.08, plant=Lamp(), R_max=6.5)
    assert c.passed and "local condition" in c.detail and c.value == pytest.approx(30.0 / 2000.0)


# --- the seed-002 decoupling determinant over the declared ranges -------------------------------------------

def _fomr_decoupling(plant=None):
    from smcgen.laws.fomr.analysis import decoupling_check, decoupling_facts
    from smcgen.pipeline.registry import find_law

    case, _ = find_law("fomr_fst_smc")
    law = case.law("fomr_fst_smc")
    if plant is not None:
        law.plant = plant
    return decoupling_check(law, decoupling_facts(law.plant), law.resolve())


def test_bundled_design_model_determinant_is_proved_over_the_output_ranges():
    c = _fomr_decoupling()
    assert c.passed and "positive on the whole box beta in [-3.14159, 3.14159], gamma in [-20, 20]" in c.detail, c.detail
    assert c.value == pytest.approx(0.230769, rel=1e-5)


def test_determinant_vanishing_inside_the_declared_range_fails_with_the_point():
    """The yaw-moment channel scaled by cos(beta): det D = 0 at beta = +-pi/2, inside [-pi, pi]."""
    from smcgen.models.fomr_single_track import FOMRSingleTrack, state_matrices

    class Tilted(FOMRSingleTrack):
        name = "fomr_tilted"

        def dynamics(self, x, u, d, th):
            A, B = state_matrices(th)
            X = ca.vertcat(x.beta, x.gamma)
            U = ca.vertcat(u.delta_f, ca.cos(x.beta) * u.M_z)
            return ca.mtimes(A, X) + ca.mtimes(B, U) + ca.vertcat(d.d1, d.d2)

    c = _fomr_decoupling(Tilted())
    assert not c.passed and "NOT proved nonzero" in c.detail and "changes sign" in c.detail, c.detail
    beta = float(c.detail.split("at beta = ")[1].split(",")[0])
    assert abs(beta) > math.pi / 2 and c.value < 0.0  # the witness: past the singular line, det D of the other sign


def test_model_file_plant_with_a_gain_sign_change_fails_inspect(tmp_path, capsys):
    """Through the user-file API: the proposed seed-000 law on a plant file whose gain flips at 1000 K (exit 1, not 70)."""
    from smcgen.cli import main

    f = tmp_path / "flipping_lamp.py"
    f.write_text(
        "import math\n"
        "import casadi as ca\n"
        "from smcgen.models.gtestd import GTESTD\n"
        "from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import TDEANNGFOFTSMCMFIPIDC\n\n"
        "class FlippingLamp(GTESTD):\n"
        "    name = 'flipping_lamp'\n\n"
        "    def dynamics(self, x, u, d, th):\n"
        "        P = (th.U_I**2 / d.R) * (ca.sin(2.0 * u.alpha) / (2.0 * math.pi) + (math.pi - u.alpha) / math.pi)\n"
        "        P = P * (1.0 - x.T1 / 1000.0)\n"
        "        return (P - th.A * th.eps * th.sigma * th.F * x.T1**4) / (th.c * th.m + th.A * th.beta + th.lam)\n\n"
        "PLANT = FlippingLamp\n"
        "LAWS = [TDEANNGFOFTSMCMFIPIDC(Ts=2e-5, L=100, name='lamp_law')]\n")
    rc = main(["inspect", "lamp_law", "--model", str(f), "--json"])
    out = capsys.readouterr().out
    assert rc == 1, out[-2000:]
    import json
    checks = {c["name"]: c for c in json.loads(out)["conditions"]}
    c = checks["tde_gain_ratio"]
    assert not c["passed"] and "changes sign" in c["detail"] and "worst point T1 = " in c["detail"], c


def test_tdesm_input_gain_over_the_outputs_declared_range():
    """x'' = (1 + x^2/2) u, the range declared on the output x only: the gain is bounded over it (up to 3 at |x| = 2)."""
    from smcgen.core import Param, ParamSet, Plant, Signal, positive
    from smcgen.laws.tde_sliding_mode import TDESlidingMode

    class Varying(Plant):
        name = "varying_gain_output_range"
        title = "varying gain"
        states = (Signal("x", "m", "position"), Signal("v", "m/s", "speed"))
        x0 = (0.0, 0.0)
        inputs = (Signal("u", "N", "force"),)
        outputs = (Signal("x", "m", "position", range=(-2.0, 2.0)),)
        params = ParamSet([Param("c", 0.5, unit="1/m^2", doc="gain variation", conditions=(positive(),))])

        def dynamics(self, x, u, d, th):
            return ca.vertcat(x.v, (1 + th.c * x.x ** 2) * u.u)

    lw = TDESlidingMode(1e-3, output="x", order=2, control="u", gains={"chi": 1.2, "lam": 5.0, "kappa": 2.0, "Delta": 0.5},
                        assume={"chi_plant": 1.0, "G_tilde_max": 0.5})
    lw.plant = Varying()
    c = {c.name: c for c in checked_conditions(lw, lw.resolve())}["tde_contraction"]
    assert not c.passed and c.value == pytest.approx(abs(1 - 3.0 / 1.2), rel=1e-9), c.detail
    assert "x in [-2, 2]" in c.detail and "worst sampled point x = " in c.detail


def test_cache_key_covers_the_declared_ranges_and_the_projection_box():
    from smcgen.core import Signal
    from smcgen.core.analysis import law_key
    from smcgen.laws.tde_sliding_mode import TDESlidingMode
    from smcgen.models.gtestd import GTESTD, GTESTDTemperatureResistance

    wider = GTESTDTemperatureResistance()  # the same class, equations and parameters; another state range
    wider.states = (Signal("T1", "K", "quartz-lamp (filament) temperature", range=(0.0, 4000.0)),)
    law = TDESlidingMode(**_tdesm())
    assert law_key(law, GTESTDTemperatureResistance()) != law_key(law, wider)
    assert law_key(law, GTESTD()) == law_key(law, GTESTD())
    cls, kw, slot, (lo, hi) = _law_of("tdesm")
    assert law_key(_projected(cls, slot, lo, hi, 1.0, **kw)) != law_key(_projected(cls, slot, 2 * lo, 2 * hi, 1.0, **kw))


def _pid_conditions(plant):
    from smcgen.laws.gtestd.pid import PID

    law = PID(Ts=2e-5)
    law.plant = plant
    return {c.name: c for c in checked_conditions(law, law.resolve())}


def test_pid_derivative_loop_is_bounded_over_the_declared_ranges():
    """The PID baseline's derivative loop: |K_td| max |dT1dot/dalpha| < K_hi proved over T1's declared range, alpha in
    [0, pi] and R in [R_min, R_max]; a plant whose slope grows with T1 inside that range fails, naming the point."""
    from smcgen.models.gtestd import GTESTD

    c = _pid_conditions(GTESTD())["derivative_loop"]
    assert c.passed and "proved on the whole box by interval arithmetic" in c.detail and "R in [3.08, 6.5]" in c.detail, c.detail

    class Steepening(GTESTD):
        name = "gtestd_steepening"

        def dynamics(self, x, u, d, th):  # the lamp's power grows 401-fold from 0 K to 4000 K
            P = (th.U_I**2 / d.R) * (ca.sin(2.0 * u.alpha) / (2.0 * math.pi) + (math.pi - u.alpha) / math.pi)
            P = P * (1.0 + x.T1 / 10.0)
            return (P - th.A * th.eps * th.sigma * th.F * x.T1**4) / (th.c * th.m + th.A * th.beta + th.lam)

    bad = _pid_conditions(Steepening())["derivative_loop"]
    assert not bad.passed and "NOT proved on the box" in bad.detail, bad.detail
    worst_T1 = float(bad.detail.split("largest sampled |dTdot1/dalpha| = ")[1].split("T1 = ")[1].split(",")[0])
    assert worst_T1 > 2000.0 and bad.value > 300 * c.value  # near the top of the range, where the slope is largest
    # at x0 (289 K) the slope is 30 times the lamp's, within the bound: the range is what fails it
    assert c.value * (1.0 + 289.1 / 10.0) < bad.bound
