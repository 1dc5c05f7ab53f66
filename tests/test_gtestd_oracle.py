"""Hand-derived values of the proposed law (seed 000 Eqs. 30, 44-49), computed independently in numpy."""
import numpy as np
import pytest

from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import CENTRES, WIDTHS, TDEANNGFOFTSMCMFIPIDC
from smcgen.cbuild.compiled import run_c


def _H(x, h):
    """Eq. (45) with the printed 4 h^2 normaliser, written out again from the paper."""
    out = []
    for i in range(len(h)):
        r = np.hypot(x[0] - CENTRES[0, i], x[1] - CENTRES[1, i])
        hi = h[i]
        if r <= hi:
            v = (hi**3 + 3 * hi**2 * (hi - r) + 3 * hi * (hi - r) ** 2 - 3 * (hi - r) ** 3) / (4 * hi**2)
        elif r <= 2 * hi:
            v = (2 * hi - r) ** 3 / (4 * hi**2)
        else:
            v = 0.0
        out.append(v)
    return np.array(out)


def test_first_two_steps_by_hand():
    Ts = 2e-5
    law = TDEANNGFOFTSMCMFIPIDC(Ts)
    inst = law.instance()
    P = inst.values
    chi, kappa, eta, Ups, iota, pq, vs = P["chi"], P["kappa"], P["eta"], P["Upsilon"], P["iota"], P["p"] / P["q"], P["varsigma"]
    phi = law.options["phi"]
    sig = lambda x, a: np.sign(x) * abs(x) ** a  # noqa: E731

    T = [289.1, 289.1 + 1e-5]  # a slow sample so that x = [e, edot] lies inside the RBF supports
    r = [289.5, 289.6]
    rd = [0.5, 0.6]
    # k = 0: no TDE estimate, no previous sample (edot = dT1*/dt), GL uses only w0 = 1
    e0 = r[0] - T[0]
    ed0 = rd[0]
    br0 = Ups * (Ts**-phi * e0 + sig(e0, pq) / iota)
    s0 = Ts * br0  # eta e0 + Ts br0 - eta e0(0) with e(0) = e0
    a0 = (rd[0] + (kappa / eta) * np.sign(s0) + br0 / eta) / chi
    out0 = inst.step(T1=T[0], T1_ref=r[0], T1_ref_dot=rd[0])
    assert out0["s"] == pytest.approx(s0, rel=1e-12)
    assert out0["alpha"] == pytest.approx(a0, rel=1e-12)
    assert out0["g0_hat"] == 0.0 and out0["G_hat"] == 0.0
    # k = 1: weights adapted once (explicit Euler of Eq. 44), GL weight w1 = -phi
    W1 = Ts * vs * eta * _H([e0, ed0], WIDTHS) * abs(s0)
    e1 = r[1] - T[1]
    ed1 = rd[1] - (T[1] - T[0]) / Ts
    D1 = Ts**-phi * (e1 - phi * e0)
    br1 = Ups * (D1 + sig(e1, pq) / iota)
    s1 = eta * e1 + (Ts * br0 + Ts * br1) - eta * e0
    g1 = float(W1 @ _H([e1, ed1], WIDTHS))
    a1 = (rd[1] + (kappa / eta + g1) * np.sign(s1) + br1 / eta) / chi
    out1 = inst.step(T1=T[1], T1_ref=r[1], T1_ref_dot=rd[1])
    assert out1["s"] == pytest.approx(s1, rel=1e-9)
    assert out1["g0_hat"] == pytest.approx(g1, rel=1e-12) and g1 > 0
    assert out1["alpha"] == pytest.approx(a1, rel=1e-12)


def test_closed_loop_obeys_eq18_and_eq49():
    """On a whole Case II run of the generated C: G_hat is Eq. (18) of the recorded trajectory, and
    alpha is Eq. (49) of the recorded G_hat, g0_hat, s and the surface bracket backed out of Eq. (30)."""
    from smcgen.cases.gtestd.study import CASE

    cl = CASE.scenario("case2").closed_loop(CASE, "gtestd_tde_anngfoftsmc_mfipidc")
    r = run_c(cl)
    v = cl.values
    Ts, d = cl.law.Ts, int(round(cl.law.options["nu"] / cl.law.Ts))
    T, a, G, g, s, e = r["T1"], r["alpha"], r["G_hat"], r["g0_hat"], r["s"], r["e"]
    k = np.arange(d, len(T))
    G_eq18 = (T[k - d + 1] - T[k - d]) / Ts - v["chi"] * a[k - d]
    assert np.allclose(G[k], G_eq18, rtol=1e-9, atol=1e-6)
    kk = np.arange(1, len(T))
    bracket = ((s[kk] - s[kk - 1]) - v["eta"] * (e[kk] - e[kk - 1])) / Ts
    a_eq49 = (-G[kk] + r["T1_ref_dot"][kk] + (v["kappa"] / v["eta"] + g[kk]) * np.sign(s[kk]) + bracket / v["eta"]) / v["chi"]
    assert np.max(np.abs(a[kk] - a_eq49)) < 1e-6  # rad; alpha spans about [-15, 13] rad
