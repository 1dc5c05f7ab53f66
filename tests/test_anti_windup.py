"""Anti-windup: every law with actuator limits holds its integral, super-twisting and adaptive states
while the control is limited (docs/equations.md#sall-actuator-limits), and is exactly the unlimited
law without limits.

* Open loop, every bundled law with a limits option: constant inputs that saturate the control from
  the first sample; the integral / adaptive slots keep their initial values, every other slot is a
  memory (delay line, window, previous sample, counter, filter) -- so a new integrating state without
  anti-windup fails the test.
* Saturating scenes: the PDA with an unreachable displacement (u pinned at +150 V), the seed-000
  physically limited scene, the Section 3 reaching laws with a limited u, FST-SMC with limited
  controls, and the generic TDESlidingMode on a user plant (a first-order thermal mass) with a
  saturating 10 K step.
"""
import math

import numpy as np
import pytest

import _fw as fw
from smcgen.codegen.generate import is_shift_register
from smcgen.core import Param, ParamSet, Plant, Signal, positive
from smcgen.core.simulate import ClosedLoop
from smcgen.pipeline.registry import find_law

PI = math.pi
FOMR_LIMITS = ((-0.01, 0.01), (-5.0, 5.0))
MFNN_LEARNED = ["mfnn_w", *[f"mfnn_a{c}_{i}" for c in (1, 2) for i in range(1, 6)], "mfnn_b1", "mfnn_b2", "mfnn_v3",
                "mfnn_v4", "mfnn_v5"]

# law key, options with limits, the slots that must hold, constant inputs that saturate the control
CASES = [
    ("gtestd_pid", {"alpha_limits": (0.0, PI)}, ["int_e"], [300.0, 1000.0, 0.0]),
    ("gtestd_pid_retuned", {"alpha_limits": (0.0, PI)}, ["int_e"], [300.0, 1000.0, 0.0]),
    ("gtestd_tde_mfipidc", {"alpha_limits": (0.0, PI)}, ["int_e"], [300.0, 1000.0, 0.0]),
    ("gtestd_tde_gtsmc_mfipidc", {"alpha_limits": (0.0, PI)}, ["gtsm_int"], [300.0, 1000.0, 0.0]),
    ("gtestd_tde_gfoftsmc_mfipidc", {"alpha_limits": (0.0, PI)}, ["gfoftsm_int"], [300.0, 1000.0, 0.0]),
    ("gtestd_tde_anngfoftsmc_mfipidc", {"alpha_limits": (0.0, PI)}, ["gfoftsm_int", "W_hat"], [300.0, 1000.0, 0.0]),
    ("pda_afsta_fontsm", {}, ["k1_hat", "omega"], [0.0, 0.5, 0.0, 1e5]),
    ("pda_afsta_fontsm_literal", {}, ["k1_hat", "int_sign_s"], [0.0, 0.5, 0.0, 1e5]),
    ("pda_msta_fontsm", {}, ["omega"], [0.0, 0.5, 0.0, 1e5]),
    ("pda_amsta_fontsm", {}, ["rho_hat", "omega"], [0.0, 0.5, 0.0, 1e5]),
    ("pda_amsta_fontsm_literal", {}, ["rho_hat"], [0.0, 0.5, 0.0, 1e5]),
    ("pda_asta_fontsm", {}, ["k1_hat", "omega"], [0.0, 0.5, 0.0, 1e5]),
    ("pda_asta_fontsm_literal", {}, ["k1_hat"], [0.0, 0.5, 0.0, 1e5]),
    *[(f"pda_{r}_reaching", {"u_limits": (-20.0, 20.0)}, ["omega"], [100.0, 0.0]) for r in ("sta", "msta1", "msta2", "fsta")],
    ("fomr_fst_smc", {"u_limits": FOMR_LIMITS}, ["sigma1_1", "sigma1_2", "int_Omega2_1", "int_Omega2_2", *MFNN_LEARNED],
     [0.2, 1.0, 0.0, 0.0, 0.0, 0.0]),
]
# slots that are memories, not integrators: allowed to run on while the control is limited
# (counter, e(0), low-pass and derivative filters, the MFNN's recurrent values)
MEMORY_SLOTS = {"k", "gtsm_e0", "gfoftsm_e0", "xdd_lpf", "D_e_r", "mfnn_k1", "mfnn_k2", "mfnn_r", "mfnn_y"}


def _law(key, **options):
    return find_law(key)[1].factory(**options)


def _slot(law, z, name):
    off = 0
    for s in law.slots:
        if s.name == name:
            return z[off:off + s.size]
        off += s.size
    raise KeyError(name)


def _open_loop(law, w, n=300):
    inst = law.instance()
    z0 = inst.z.copy()
    outs = [list(inst.step_vector(np.array(w, dtype=float)).values()) for _ in range(n)]
    assert inst.status == 0
    return z0, inst.z.copy(), np.array(outs)


@pytest.mark.parametrize("key,options,held,w", CASES, ids=[c[0] for c in CASES])
def test_integral_and_adaptive_states_hold_while_limited(key, options, held, w):
    law = _law(key, **options)
    z0, z, outs = _open_loop(law, w)
    lims = law.options.get("alpha_limits") or law.options.get("u_limits")
    lims = [lims] if not isinstance(lims[0], (tuple, list)) else list(lims)
    for i, (lo, hi) in enumerate(lims):
        assert np.all((outs[:, i] <= lo) | (outs[:, i] >= hi)), f"{key}: control {i} not limited throughout"
    for name in held:
        assert np.array_equal(_slot(law, z, name), _slot(law, z0, name)), f"{key}: {name} moved while limited"
    for s in law.slots:  # every other slot is a memory
        memory = is_shift_register(s) or s.doc.startswith("delay line") or s.name.endswith("_prev") or s.name in MEMORY_SLOTS
        assert s.name in held or memory, \
            f"{key}: slot {s.name} is neither held by the anti-windup nor a memory"
    unlimited = _law(key, **{k: None for k in ("alpha_limits", "u_limits") if k in law.options})
    z0u, zu, _ = _open_loop(unlimited, w)
    assert any(not np.array_equal(_slot(unlimited, zu, n), _slot(unlimited, z0u, n)) for n in held), \
        f"{key}: without limits the same inputs should move the states (the test could not fail)"


def test_pda_states_do_not_drift_with_u_pinned_at_150_V():
    """x_d = 0.3 mm is beyond the stroke at 150 V (0.15 mm): u stays at +150 V for 5 s.  Before
    anti-windup omega drifted from -0.11 to -7.29 and k1_hat from 192 to 296 over these 50 000 steps."""
    from smcgen.models.pda import PDA

    N = 50_000
    for key in ("pda_afsta_fontsm", "pda_msta_fontsm", "pda_amsta_fontsm", "pda_asta_fontsm"):
        law = _law(key)
        cl = ClosedLoop(law, PDA(), N, {"xd": np.full(N, 0.3), "xd_dot": np.zeros(N), "xd_ddot": np.zeros(N)}, n_sub=4)
        r = cl.run_reference()
        u = r["u"]
        pinned = np.flatnonzero(u == 150.0)
        assert pinned.size > 0.9 * N and pinned[0] < 0.1 * N
        window = slice(pinned[0] + 1000, N)
        assert np.all(u[window] == 150.0)
        for name in ("omega", "k1_hat", "rho_hat"):
            if name in r.output_names:
                v = r[name][window]
                assert np.ptp(v) <= 1e-9 * max(1.0, np.max(np.abs(v))), f"{key}: {name} drifts by {np.ptp(v):.3g} with u pinned"


def test_limited_seed000_scene_holds_the_surface_integrals():
    """Physically limited scene (0 <= alpha <= pi, saturated for the whole run): the sliding-surface
    integrals of Eqs. (30) and (65) stay far smaller than without limits."""
    from smcgen.cases.gtestd.study import CASE

    N = 10_000
    for key, slot in (("gtestd_tde_gtsmc_mfipidc", "gtsm_int"), ("gtestd_tde_gfoftsmc_mfipidc", "gfoftsm_int"),
                      ("gtestd_tde_anngfoftsmc_mfipidc", "gfoftsm_int")):
        final = {}
        for scene in ("case2", "case2_limited"):
            cl = fw.short_loop(CASE, CASE.scenario(scene), key, N)
            r = cl.run_reference()
            final[scene] = float(np.max(np.abs(_slot(cl.law, r.z_final, slot))))
        assert final["case2_limited"] < 0.01 * final["case2"], (key, final)


def test_reaching_law_with_limited_u_does_not_overshoot():
    """Section 3 with |u| <= 20 and s(0) = 200: omega stays 0 while u is limited, so s does not
    overshoot below 0 once it arrives."""
    from smcgen.models.sliding_variable import SlidingVariable

    for r in ("sta", "msta1", "msta2", "fsta"):
        law = _law(f"pda_{r}_reaching", u_limits=(-20.0, 20.0))
        N = 150_000
        cl = ClosedLoop(law, SlidingVariable(), N, {"s_ref": np.zeros(N)}, dist=np.zeros((N, 1)), x0=[200.0])
        res = cl.run_reference()
        lim = np.flatnonzero(res["u"] == -20.0)
        assert lim.size > 0.5 * 200.0 / 20.0 / law.Ts
        assert np.all(res["omega"][: lim[-1] + 1] == 0.0)
        assert res.y[:, 0].min() > -1.0, (r, res.y[:, 0].min())


def test_fst_smc_limits_are_off_by_default_and_hold_the_adaptation():
    law = _law("fomr_fst_smc")
    assert law.options["u_limits"] is None
    limited = _law("fomr_fst_smc", u_limits=FOMR_LIMITS)
    with pytest.raises(Exception, match=r"u_limits .* violates one \(lo, hi\) per control \(2 controls\)"):
        _law("fomr_fst_smc", u_limits=((0.0, 1.0),))
    from smcgen.cases.fomr.study import CASE

    cl = fw.short_loop(CASE, CASE.scenario("case1"), "fomr_fst_smc", 2000)
    r = ClosedLoop(limited, cl.plant, cl.N, cl.exo_dict, dist=cl.dist, x0=cl.x0, n_sub=cl.n_sub).run_reference()
    d, mz = r["delta_f"], r["M_z"]
    assert np.all(np.abs(d) <= 0.01) and np.all(np.abs(mz) <= 5.0)
    sat = (np.abs(d) == 0.01) | (np.abs(mz) == 5.0)
    assert sat.sum() > 100
    s1 = r["sigma1_1"]
    assert np.all(np.diff(s1)[sat[:-1]] == 0.0)  # sigma1 does not adapt on a limited sample


class ThermalMass(Plant):
    """C dT/dt = P - (T - T_amb) / R: a first-order thermal mass (time constant R C = 50 s)."""

    name = "thermal_mass"
    title = "first-order thermal mass"
    states = (Signal("T", "K", "temperature"),)
    x0 = (300.0,)
    inputs = (Signal("P", "W", "heater power"),)
    outputs = (Signal("T", "K", "measured temperature", range=(0.0, 1000.0), range_reason="a heated mass in a room"),)
    params = ParamSet([Param("C", 100.0, unit="J/K", doc="heat capacity", conditions=(positive(),)),
                       Param("R", 0.5, unit="K/W", doc="thermal resistance to ambient", conditions=(positive(),)),
                       Param("T_amb", 300.0, unit="K", doc="ambient temperature")])

    def dynamics(self, x, u, d, th):
        return (u.P - (x.T - th.T_amb) / th.R) / th.C


def test_generic_law_saturating_step_on_a_thermal_mass():
    """TDESlidingMode(order=1) with 0 <= P <= 50 W, a 10 K step (the heater saturates for ~25 s):
    without anti-windup its surface integral wound up and T overshot by 40 %; a PI with conditional
    integration on the same plant overshoots by a fraction of a per cent."""
    from smcgen.laws.tde_sliding_mode import TDESlidingMode

    Ts, N, lim = 0.1, 6000, (0.0, 50.0)
    law = TDESlidingMode(Ts, name="thermal_smc", output="T", order=1, control="P", unit="K", u_limits=lim,
                         gains={"chi": 0.01, "lam": 0.05, "kappa": 0.5, "Delta": 0.5},
                         input_ranges={"T_ref": (0.0, 1000.0), "T_ref_dot": (-100.0, 100.0)})
    plant = ThermalMass()
    cl = ClosedLoop(law, plant, N, {"T_ref": np.full(N, 310.0), "T_ref_dot": np.zeros(N)})
    r = cl.run_reference()
    T, P = r.y[:, 0], r["P"]
    assert np.sum(P == lim[1]) > 200  # the step saturates the heater
    overshoot = (T.max() - 310.0) / 10.0
    assert overshoot < 0.02, f"overshoot {100 * overshoot:.1f} %"
    assert abs(T[-1] - 310.0) < 1e-3
    # the PI with anti-windup beside it (same plant, same limits)
    x, integ, Tpi = 300.0, 0.0, []
    F = plant.discretize(Ts, 4)
    th = plant.theta()
    for _ in range(N):
        e = 310.0 - x
        u_unl = 20.0 * e + 0.4 * (integ + Ts * e)
        if lim[0] <= u_unl <= lim[1] or (u_unl > lim[1]) != (e > 0):
            integ += Ts * e
        u = min(max(u_unl, lim[0]), lim[1])
        x = float(F(x, u, [], th))
        Tpi.append(x)
    assert (max(Tpi) - 310.0) / 10.0 < 0.02
    # the C closed loop is the reference, bit for bit
    from smcgen.cbuild.compiled import run_c

    c = run_c(cl)
    assert c.status == 0 and np.array_equal(c.out, r.out)
