"""Stability analysis of the seed-001 FONTSM laws, derived from each law's step graph and the PDA model.

Every controller of the paper is a TDE law on the ultra-local model ``Mbar x'' + H = u`` (Eq. 4; ``H``
lumps everything else, ``xi = (H - H_hat) / Mbar`` is the TDE error in acceleration units).
:mod:`smcgen.core.analysis` reads the law's CasADi step -- the FONTSM manifold ``s = e' + alpha1
D^l1[.] + alpha2 D^(l2-1)[.]`` with its four Grunwald-Letnikov operators (checked against
independently computed weights), the TDE estimate ``H_hat``, the reaching term and the
super-twisting state -- and forms the continuous-time closed loop in SymPy:

* ``ds/dt`` by the chain rule, ``d/dt D^a[f] = D^(a+1)[f]`` (the law's own next-order operator on
  the same window), ``x'' = (u - H) / Mbar`` with ``u`` the law's command before the voltage limits;
  the result is the law's reaching law plus ``xi`` (Eq. 23 for AFSTA, Table 1 forms for the baselines);
* for AFSTA, Step 2 of Appendix B: ``z = [sig(s)^(1/2), omega + xi]`` and ``dz/dt = A z / (2|z1|)``
  with ``A`` *computed* from the derived closed loop (both signs of s), ``Q = -(A^T P + P A)`` for the
  paper's ``P`` (Eq. 32), ``k3_hat`` read off the law (Eq. 10 = Eq. 35); then the proof of
  ``mu_min(Q) >= 2 eps`` on the box ``0 <= |z1|^(2p-1) <= eps1^(p-1/2)``, ``|psi| <= 2L``: ``det(Q - 2 eps I)``
  is affine in k1 with positive slope and concave in ``(r, psi)``, so its minimum is at a vertex and
  ``mu_min(Q) >= 2 eps`` on the whole box iff ``k1_hat >= k1_req``, the largest vertex threshold; the
  check passes when the floor the adaptive law keeps (k_m less one Euler step, sampled from the law's
  update) is >= k1_req;
* Step 1 (``|s| > eps1``): the reaching condition ``s ds/dt <= -eta |s|`` from the worst case over
  ``|omega + xi| <= omega_bar_max`` and ``k1_hat >=`` its floor.

Finding (kept from the earlier analysis, now computed from the derived ``A``): the printed gain
condition (11) times (1 - delta) equals the ``Q > 0`` threshold at the vertex ``r = 0, psi = 2L``; it does
not secure ``mu_min(Q) >= 2 eps``, which needs about twice the gain.  Eq. (12) is also evaluated with
the sign of the cross term corrected (docs/equations.md#s001-fixed-time-bound).

The plant enters through its graph: x has relative degree 3 in the command u (the amplifier lag)
and 2 in the amplifier output u_a; the order-2 TDE reads the lag as part of H (assumption u_a = u),
and the TDE condition uses ``m/T_em = 1 / (d x'' / d u_a)`` computed from the model.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import sympy as sp

from smcgen.core.analysis import (Analysis, Bound, Bounded, ContinuousModel, Reaching, ReachingResult, StepGraph,
                                  cancel_by_value, combine, expr_text, lumped_split, numeric, prove_form, reaching, remainder_assumption,
                                  sampled_property, SampledLaw, sampled_twisting_law)
from smcgen.core.decoupling import analyse_decoupling
from smcgen.core.interval import evaluate as interval_evaluate
from smcgen.core.law import CheckResult, Evidence
from smcgen.core.params import Param, ParamSet, in_range, nonnegative, positive
from smcgen.core.translate import rewrite, sympy_const, to_sympy
from smcgen.laws.blocks.gl import gl_evidence
from smcgen.laws.blocks.tde import tde_terms
from smcgen.laws.pda.implicit_analysis import solve_inclusion
from smcgen.models.pda import PDA

__all__ = ["plant_facts", "relative_degree_check", "tde_condition", "gain_evidence", "FRACTIONAL", "fontsm_model",
           "sliding_dynamics", "FONTSMAnalysis", "MSTAAnalysis", "AMSTAAnalysis", "ASTAAnalysis", "tde_error",
           "AFSTAAnalysis", "fixed_time_bound", "ReachingLawAnalysis"]

NFP = "not from paper"
AFSTA_ASSUMPTIONS = ParamSet(
    [
        Param("L", 0.5, unit="mm/s^3", doc="bound of |d xi/dt|, xi = TDE error / Mbar (assumed)", symbol="L", eq="Eq. 11-13, 23", conditions=(nonnegative(),), source=NFP),
        Param("lam", 1.0, unit="-", doc="Lyapunov-matrix parameter lambda of Eq. (32)", symbol="lambda", eq="Eq. 11, 32", conditions=(positive(),), source=NFP),
        Param("delta", 0.1, unit="-", doc="delta of Eq. (11)", symbol="delta", eq="Eq. 11, 13", conditions=(in_range(0.0, 1.0),), source=NFP),
        Param("k1_hat0", 190.0, unit="(mm/s)^(1/2)/s", doc="k1_hat(0) (= k_m in the simulations)", symbol="k1_hat(0)", eq="Eq. 13", conditions=(positive(),), source=NFP),
        Param("omega_bar_max", 30.0, unit="mm/s^2", doc="bound of |omega + xi| while |s| > eps1 (Step 1, assumed)", symbol="|omega_bar|", eq="Eq. 23-26", conditions=(nonnegative(),), source=NFP),
        Param("xi_max", 30.0, unit="mm/s^2", doc="bound of |xi| (the implicit form's residual band Ts xi_max, assumed)", symbol="xi_max", eq="docs/implicit.md", conditions=(nonnegative(),), source=NFP),
    ]
)
TRAJECTORY = "smcgen run: table pda_trajectory"
_LAMBDAS: dict = {}


def _pretty(e) -> str:
    return sp.sstr(e).replace("/", " / ")


# --- the plant ----------------------------------------------------------------------------------------

def plant_facts(plant=None) -> dict:
    """From the plant's graph: relative degree of x in u and in the amplifier output u_a, and
    m/T_em = 1 / (d x''/d u_a) (SymPy, and its value at the nominal parameters without load)."""
    plant = plant or PDA()
    res = analyse_decoupling(plant)
    x = ca.SX.sym("x", plant.nx)
    u = ca.SX.sym("u", plant.nu)
    d = ca.SX.sym("d", plant.nd)
    th = ca.SX.sym("th", len(plant.params))
    f = plant.f(x, u, d, th)
    y = plant.h(x, th)
    names = [s.name for s in plant.states]
    iua = names.index("ua")
    lie = y
    order_ua, dua = None, ca.SX(0)
    for k in range(1, plant.nx + 1):
        lie = ca.mtimes(ca.jacobian(lie, x), f)
        dua = ca.jacobian(lie, x[iua])
        if not dua.is_zero():
            order_ua = k
            break
    xs = [sp.Symbol(n, real=True) for n in names]
    ds = [sp.Symbol(s.name, real=True) for s in plant.disturbances]
    ts = [sp.Symbol(n, positive=True) for n in plant.params.names]
    gain = to_sympy(dua, [(x, xs), (d, ds), (th, ts), (u, [sp.Symbol("u", real=True)])])
    M = sp.simplify(1 / gain)
    vals = plant.params.defaults()
    sub = {**{t: vals[t.name] for t in ts}, **{dd: v for dd, v in zip(ds, plant.d_nominal)}}
    M_load = M.subs({t: vals[t.name] for t in ts})
    # over the declared ranges of the disturbances (docs/equations.md#sall-analysis-round-two); none declared: local
    box = [(dd, sg.range) for dd, sg in zip(ds, plant.disturbances) if getattr(sg, "range", None) is not None]
    M_range = None
    if box:
        grids = [np.linspace(float(r[0]), float(r[1]), 201) if all(np.isfinite(r)) else None for _, r in box]
        if all(g is not None for g in grids):
            fM = sp.lambdify([dd for dd, _ in box], M.subs({t: vals[t.name] for t in ts}).subs(
                {dd: v for dd, v in zip(ds, plant.d_nominal) if dd not in {b for b, _ in box}}), "numpy")
            mesh = np.meshgrid(*grids, indexing="ij")
            Mv = np.broadcast_to(np.asarray(fM(*mesh), dtype=float), mesh[0].shape)
            M_range = (float(np.min(Mv)), float(np.max(Mv)), ", ".join(f"{dd} in [{r[0]:g}, {r[1]:g}]" for dd, r in box),
                       _gain_enclosure(plant, dua, x, u, d, th, box, ds))
    return {"order_u": res.relative_degrees[0], "order_ua": order_ua, "M": M, "M_value": float(M.subs(sub)),
            "M_load": M_load, "load": ds[0], "plant": plant.name, "M_range": M_range}


def _gain_enclosure(plant, dua, x, u, d, th, box, ds) -> tuple[float, float]:
    """An enclosure of ``d x''/d u_a`` over the declared disturbance ranges (the other disturbances nominal, the
    parameters at their defaults) by interval arithmetic (:func:`smcgen.core.interval.evaluate`) on sub-boxes:
    every value of the gain on the box lies in the returned interval."""
    names = [str(dd) for dd, _ in box]
    lo0 = np.array([float(v) for v in plant.d_nominal])
    hi0 = lo0.copy()
    for dd, r in box:
        i = ds.index(dd)
        lo0[i], hi0[i] = float(r[0]), float(r[1])
    n_split = max(2, int(round(4096 ** (1.0 / max(len(names), 1)))))
    axes = [np.linspace(lo0[i], hi0[i], n_split + 1) if hi0[i] > lo0[i] else np.array([lo0[i], lo0[i]]) for i in range(len(lo0))]
    cells = np.meshgrid(*[np.arange(len(a) - 1) for a in axes], indexing="ij")
    idx = np.column_stack([c.ravel() for c in cells])
    lo = np.column_stack([axes[i][idx[:, i]] for i in range(len(lo0))])
    hi = np.column_stack([axes[i][idx[:, i] + 1] for i in range(len(lo0))])
    defaults = plant.params.defaults()
    th_v = ca.DM([float(defaults[n]) for n in plant.params.names])
    g = ca.substitute(ca.substitute(dua, th, th_v), u, ca.DM.zeros(plant.nu))
    if ca.depends_on(g, x):  # the gain reads a state: nothing bounded here (the state has no range in this box)
        return (-math.inf, math.inf)
    f = ca.Function("gain", [d], [g])
    glo, ghi = interval_evaluate(f, lo, hi)
    return float(np.min(glo)), float(np.max(ghi))


def relative_degree_check(facts: dict) -> CheckResult:
    """The condition that x has relative degree 2 in the amplifier output u_a (the ultra-local model, Eq. 4)."""
    ok = facts["order_ua"] == 2
    ev = Evidence("x has relative degree 2 in the amplifier output u_a (the TDE estimates x'')", ok, "symbolic",
                  differs="" if ok else f"relative degree {facts['order_ua']} in u_a")
    return CheckResult(
        "relative_degree", "relative degree of x in u_a = 2 (ultra-local model Mbar x'' + H = u, Eq. 4)", "Eq. 1, 4", ok,
        value=float(facts["order_ua"] or 0), bound=2.0,
        detail=(f"derived from the plant {facts['plant']}: relative degree {facts['order_u']} in the command u (the "
                "amplifier lag), 2 in u_a; the order-2 TDE treats the lag as part of H"),
        origin="derived", origin_detail=f"plant model {facts['plant']} (Lie derivatives); assumption u_a = u (fast amplifier)",
        evidence=[ev])


def tde_condition(values: dict, facts: dict) -> CheckResult:
    """0 < Mbar / (m/T_em) < 2, m/T_em from the plant's graph: the TDE loop converges (docs/equations.md#s001-tde)."""
    M = facts["M_value"]
    r = values["Mbar"] / M
    where = " at the nominal disturbances (no load): a local condition, the plant declares no disturbance range"
    mr = facts.get("M_range")
    ok_box = True
    if mr is not None:  # the worst end of Mbar/M over the declared range
        ends = [values["Mbar"] / m for m in mr[:2] if m != 0]
        r = min(ends, key=lambda x: min(x, 2.0 - x)) if len(ends) == 2 else math.nan
        glo, ghi = mr[3]
        rl, rh = sorted((values["Mbar"] * glo, values["Mbar"] * ghi))  # Mbar / M = Mbar d x''/d u_a
        ok_box = bool(0.0 < rl and rh < 2.0)
        where = (f" over {mr[2]}: m/T_em in [{mr[0]:.6g}, {mr[1]:.6g}] (201-point grid), the worst end used; "
                 f"Mbar / (m/T_em) in [{rl:.6g}, {rh:.6g}] by interval arithmetic on the whole range: "
                 + ("0 < ratio < 2 proved" if ok_box else "0 < ratio < 2 NOT proved"))
    return CheckResult(
        "tde_gain_ratio", "0 < Mbar / (m/T_em) < 2", "Eq. 3-5 (standard TDC condition, docs/equations.md#s001-tde)",
        0.0 < r < 2.0 and ok_box, value=r, bound=2.0, lower=0.0,
        detail=f"Mbar = {values['Mbar']:g} V s^2/mm, m/T_em = {sp.sstr(facts['M'])} = {M:.6g} V s^2/mm (derived from the plant){where}",
        latex=r"0 < \bar M T_{em}/m < 2", origin="derived",
        origin_detail=f"plant model {facts['plant']}: m/T_em = 1/(d x''/d u_a) at the nominal parameters",
        checked_along=TRAJECTORY,
        evidence=[gain_evidence(facts)])


def gain_evidence(facts: dict) -> Evidence:
    """That the plant's m/T_em = 1/(d x''/d u_a) exists: relative degree 2 in u_a, finite and nonzero at the nominal point."""
    M = facts["M_value"]
    ok = facts["order_ua"] == 2 and math.isfinite(M) and M != 0.0
    return Evidence("m/T_em = 1/(d x''/d u_a) from the plant's x'' (finite, nonzero)", ok, "symbolic",
                    differs="" if ok else (f"relative degree {facts['order_ua']} in u_a" if facts["order_ua"] != 2
                                           else f"m/T_em = {M!r} at the nominal point"),
                    detail=f"m/T_em = {sp.sstr(facts['M'])} = {M:.6g}")


# --- the FONTSM closed loop ---------------------------------------------------------------------------------

# the FONTSM block's tags of D^l1, D^(l1+1), D^(l2-1), D^l2 (each the rate of the one before it)
FRACTIONAL = (("fontsm_f1_l1", "fontsm_f1_hist", "lambda1", 0.0, "fontsm_f1_l1p1"),
              ("fontsm_f1_l1p1", "fontsm_f1_hist", "lambda1", 1.0, None),
              ("fontsm_f2_l2m1", "fontsm_f2_hist", "lambda2", -1.0, "fontsm_f2_l2"),
              ("fontsm_f2_l2", "fontsm_f2_hist", "lambda2", 0.0, None))


def fontsm_model(g: StepGraph, law) -> tuple[ContinuousModel, dict]:
    """The continuous-time reading of a FONTSM law: manifold, GL operators, TDE; returns (model, symbols)."""
    o = law.options
    for n, v in getattr(law, "fixed_params", {}).items():  # powers = "fixed": the step reads the number, and so does the analysis
        g.symbols[n] = sympy_const(v)
    keep = ["H_hat", "s"] + [f[0] for f in FRACTIONAL]
    for t in ("k1_hat", "k3_hat", "rho_hat", "k2_hat"):
        if g.has_tag(t):
            keep.append(t)
    cm = ContinuousModel(g, keep)
    x, xd, xd1, xd2 = (g.sym(n) for n in ("x", "xd", "xd_dot", "xd_ddot"))
    S = {"x": x, "xd": xd, "xdot": sp.Symbol("x_dot", real=True), "xddot": sp.Symbol("x_ddot", real=True),
         "xi": sp.Symbol("xi", real=True), "Mbar": g.sym("Mbar"), "Hh": g.tag_symbol("H_hat"), "s": g.tag_symbol("s"),
         "psi": sp.Symbol("psi", real=True)}
    cm.rate(xd, xd1)
    cm.rate(xd1, xd2)
    cm.rate(x, S["xdot"])
    cm.rate(S["xdot"], S["xddot"])
    cm.backward_difference("edot", "x", "x_prev", reference=xd1, derivative=S["xdot"])
    e = xd - x
    for k, (slot, sig_name) in enumerate((("fontsm_f1_hist", "sigma1"), ("fontsm_f2_hist", "sigma2"))):
        if slot not in g.slots:
            continue
        cur = g.next(slot)[0]
        cm.evidence.append(prove_form(g, f"window {slot} holds sig(e)^{sig_name} (Eq. 7)", cur,
                                      sp.sign(e) * sp.Abs(e) ** g.sym(sig_name)))
    gl = o.get("fractional", "gl") == "gl"
    for tag, slot, lam, shift, nxt in FRACTIONAL:
        order = float(o[lam]) + shift
        if gl:
            cur = g.next(slot)[0]
            cm.evidence.append(gl_evidence(g, tag, cur, slot, order, o["L"], f"{tag} = D^{order:g} by Grunwald-Letnikov, memory {o['L']}"))
        if nxt is not None:
            cm.reading(g.tag_symbol(tag), rate=g.tag_symbol(nxt))
    if not gl:
        cm.evidence.append(Evidence("D^a by the SOE-GL operator (option fractional); d/dt D^a = D^(a+1) assumed", True, "structural",
                                    detail="an approximation of the GL operators of Eq. (7); not compared with GL here"))
    a1, a2 = g.sym("alpha1"), g.sym("alpha2")
    D = {t: g.tag_symbol(t) for t, *_ in FRACTIONAL}
    cm.evidence.append(prove_form(g, "s = e' + alpha1 D^l1[sig(e)^s1] + alpha2 D^(l2-1)[sig(e)^s2] (Eq. 7)", "s",
                                  g.tag_symbol("edot") + a1 * D["fontsm_f1_l1"] + a2 * D["fontsm_f2_l2m1"], keep=cm.keep))
    # the TDE (Eqs. 5-6): H_hat = u(t - Dt) - Mbar x''(t - Dt), central difference after start-up
    if o.get("lpf_hz") is None:
        deriv, u_del = tde_terms(g, "tde", x, law.d, 2, "central")
        cm.evidence.append(prove_form(g, "H_hat = u(t - Dt) - Mbar x''(t - Dt), central difference (Eqs. 5-6)", "H_hat",
                                      u_del - S["Mbar"] * deriv, subs=cm.steady))
    else:
        cm.evidence.append(Evidence("H_hat with the low-pass filtered x''(t - Dt) (option lpf_hz)", True, "structural",
                                    detail="the filter adds lag inside the TDE loop; its form is not compared with Eq. (5)"))
    for slot in ("omega", "k1_hat", "rho_hat", "int_sign_s"):  # Euler-updated states: rate = (z(k+1) - z(k)) / Ts
        if slot in g.slots:
            cm.reading(g.slot_symbols[slot], rate=cm.sympy((g.next(slot) - g.slots[slot].sym) / g.Ts))
    for tag in ("k3_hat", "k2_hat"):  # gains that are functions of k1_hat
        if g.has_tag(tag):
            ex = g.sympy(tag, keep=["k1_hat"])
            cm.reading(g.tag_symbol(tag), rate=cm.derivative(ex)[0])
    return cm, S


def sliding_dynamics(cm: ContinuousModel, S: dict):
    """(ds/dt, d omega/dt, missing rates) of the continuous-time closed loop, omega the super-twisting state."""
    g = cm.g
    sdot, missing = cm.derivative(cm.sympy("s"))
    sdot = sp.expand(sdot.subs(S["xddot"], (cm.sympy("u") - S["Hh"] - S["Mbar"] * S["xi"]) / S["Mbar"]))
    wdot = None
    if g.has_tag("omega"):
        wdot, m2 = cm.derivative(cm.sympy("omega"))
        missing = missing + m2
        wdot = sp.expand(wdot)
    return sdot, wdot, missing


def _sig(s, a):
    return sp.sign(s) * sp.Abs(s) ** a


def _sides_equal(a, b, s) -> bool:
    t = sp.Symbol("t_s", positive=True)
    for sd in (1, -1):
        if sp.piecewise_fold(sp.expand((a - b).subs(s, sd * t))) != 0:
            return False
    return True


class FONTSMAnalysis(Analysis):
    """The four FONTSM laws: the derived sliding dynamics against the paper's reaching law, the TDE condition."""

    def __init__(self, law, plant=None):
        super().__init__(law, plant or PDA())

    def facts(self):
        return self.derived["facts"]

    def paper_form(self, g: StepGraph, S: dict):
        """The printed closed loop of the law: ``(ds/dt without xi, domega/dt or None, text)``.

        The hook an analysis subclass writes for its law's reaching term (:class:`MSTAAnalysis`,
        :class:`AMSTAAnalysis`, :class:`ASTAAnalysis`, :class:`AFSTAAnalysis`); a law picks its
        analysis class (``PDALaw.analysis_class``), so the form follows the law's structure and is
        inherited by a subclass under any name.  None here: no printed form is declared, and the
        closed-loop condition reports that it does not apply.
        """
        return None

    def derive(self, g: StepGraph) -> dict:
        cm, S = fontsm_model(g, self.law)
        sdot, wdot, missing = sliding_dynamics(cm, S)
        sdot = cancel_by_value(cm, sdot, ["H_hat"])  # H_hat used in an equal, rebuilt form cancels by value
        form = self.paper_form(g, S)
        if form is None:
            text = "no printed reaching law declared for this analysis"
            ev = Evidence("ds/dt = reaching law + xi", False, "symbolic",
                          differs=f"{type(self).__name__} declares no paper_form (the law's analysis_class names the form)")
        else:
            exp_s, exp_w, text = form
            ok_s = _sides_equal(sdot, exp_s + S["xi"], S["s"])
            ok_w = exp_w is None or (wdot is not None and _sides_equal(wdot, exp_w, S["s"]))
            ev = Evidence(f"ds/dt = reaching law + xi: {text}", ok_s and ok_w and not missing, "symbolic",
                          differs="" if ok_s and ok_w else ("ds/dt: " + sp.sstr(sdot) if not ok_s else "domega/dt: " + sp.sstr(wdot)))
        own = {g.sym(n) for n in self.law.params.names} | (set(exp_s.free_symbols) if form is not None else set())
        split = lumped_split(sdot, S["s"], {"H_hat": S["Hh"]}, [Bounded(S["xi"], sp.Symbol("L"))], own,
                             stated={S["xi"]: "xi = (H - H_hat)/Mbar with |d xi/dt| <= L (absorbed by omega)"})
        return {"split": split, "facts": plant_facts(self.plant), "sdot": sdot, "wdot": wdot, "missing": missing,
                "evidence": cm.evidence, "form": ev, "text": text, "S": S, "omega_expr": cm.sympy("omega") if g.has_tag("omega") else None}

    def loop_check(self) -> CheckResult:
        d = self.derived
        w = f", domega/dt = {sp.sstr(d['wdot'])}" if d["wdot"] is not None else ""
        return CheckResult(
            "closed_loop_surface", f"ds/dt = {sp.sstr(d['sdot'])}{w}", "Eq. 23 / Table 1", d["form"].applies,
            detail="u of the law (before the voltage limits) substituted into ds/dt with Mbar x'' + H = u, H = H_hat + Mbar xi; "
            + d["split"]["text"], assumed=remainder_assumption(d["split"]),
            origin="derived", origin_detail="law graph (s, D^a operators, H_hat, R, omega) + ultra-local model of the plant",
            evidence=[combine("closed-loop sliding dynamics from the law graph", d["evidence"]), d["form"]],
            paper=d["text"], paper_relation="equal (plus the TDE error xi)" if d["form"].applies else "differs")

    def conditions(self, values, assumptions=None):
        facts = self.facts()
        return [relative_degree_check(facts), self.loop_check(), tde_condition(values, facts)]

    # the sampled law of the baselines (docs/equations.md#sall-sampled-law) ------------------------------------
    SAMPLED_S0 = 1.0  # mm/s: where the iterated map starts (far above the Ts^2 band)
    SAMPLED_STEPS = 4000  # samples of the map: with k1 ~ 200 its band settles within them (as with 20000 to 1e-5)

    def gain_range(self, values) -> dict:
        """``{adaptive gain tag: (low, high)}`` over which the sampled map is taken (none: fixed gains)."""
        return {}

    def gain_laws(self) -> dict:
        """``{tag: SymPy expression in the other gains}`` for the gains the law computes from an adaptive one."""
        return {}

    def sampled(self, values, assumptions=None):
        """The sampled super-twisting map of ``(s, z = omega + xi)`` of a baseline (docs/equations.md#sall-sampled-law).

        ``ds/dt`` and ``domega/dt`` are the derived closed loop; the map is taken with each adaptive gain at
        both ends of its range (:meth:`gain_range`), the larger band and the smaller ``Ts_max`` reported;
        ``xi`` constant over the sample (``|d xi/dt| = 0``: the baselines state no bound of it).  Empty
        when the law has no super-twisting state (the printed variants).
        """
        d = self.derived
        w = d.get("omega_expr")
        if w is None or d["wdot"] is None or not w.is_Symbol:
            return []
        S = d["S"]
        z = sp.Symbol("z_omega", real=True)
        sd0 = sp.expand(d["sdot"].subs(w, z - S["xi"]))
        rng = self.gain_range(values)
        laws = self.gain_laws()
        names = sorted(rng)
        ends = [dict(zip(names, c)) for c in ([[rng[n][0] for n in names], [rng[n][1] for n in names]] if names else [[]])]
        span = ", ".join(f"{n} in [{rng[n][0]:g}, {rng[n][1]:g}]" for n in names)
        res = []
        for end in ends:
            sub = {}
            for sym in sd0.free_symbols | d["wdot"].free_symbols:
                if sym.name in end:
                    sub[sym] = end[sym.name]
            for tag, ex in laws.items():
                v = ex.subs({x: end[x.name] for x in ex.free_symbols if x.name in end})
                v = v.subs({x: values[x.name] for x in v.free_symbols if x.name in values})
                sub.update({x: v for x in sd0.free_symbols | d["wdot"].free_symbols if x.name == tag})
            sd, wd = sd0.subs(sub), d["wdot"].subs(sub)
            at = ", ".join(f"{n} = {end[n]:g}" for n in names)
            res.append((at, sampled_twisting_law(
                "s", sd, wd, S["s"], z, values, self.law.Ts, self.SAMPLED_S0, 0.0,
                "explicit Euler of the ultra-local model Mbar x'' + H = u with u held over Ts (the derived ds/dt and "
                "domega/dt), xi constant over the sample (|d xi/dt| = 0), from s = "
                f"{self.SAMPLED_S0:g} mm/s" + (f", the adaptive gains at both ends of their range ({span})" if names else ""),
                steps=self.SAMPLED_STEPS)))
        if len(res) == 1:
            return [res[0][1]]
        worst = max(res, key=lambda r: r[1].band if math.isfinite(r[1].band) else math.inf)[1]
        tmax = min(r[1].Ts_max for r in res)
        detail = "; ".join(f"at {a}: band {r.band:.6g}, Ts_max {r.Ts_max:.6g} s" for a, r in res) + f". {worst.detail}"
        return [SampledLaw(worst.signal, worst.discretisation, worst.band, worst.Ts, tmax, all(r.holds for _, r in res),
                           worst.order, detail)]

    def bounds(self, values, assumptions=None):
        facts = self.facts()
        Mbar = values["Mbar"]
        M_of = sp.lambdify([facts["load"]], facts["M_load"], "numpy")
        return [Bound("Mbar / (m_eff/T_em) (load drift)", 2.0, "-",
                      lambda run, law, v: Mbar / np.broadcast_to(M_of(run["m_load"]), run["m_load"].shape),
                      used_by="tde_gain_ratio")]


class MSTAAnalysis(FONTSMAnalysis):
    """MSTA-FONTSM: the MSTA2 reaching law of Table 1 (Eq. 16)."""

    def paper_form(self, g, S):
        s, w = S["s"], g.slot_symbols.get("omega")
        k = {n: g.sym(n) for n in g.law.params.names}
        return -k["k1"] * _sig(s, sp.Rational(1, 2)) - k["k2"] * s + w, -k["k3"] * sp.sign(s) - k["k4"] * s, "MSTA2 of Table 1 (Eq. 16)"


class AMSTAAnalysis(FONTSMAnalysis):
    """AMSTA-FONTSM: adaptive MSTA1 of Table 1 (Eqs. 17-18), or Eq. (17) as printed (option variant)."""

    def paper_form(self, g, S):
        s, w = S["s"], g.slot_symbols.get("omega")
        k = {n: g.sym(n) for n in g.law.params.names}
        rho = g.tag_symbol("rho_hat")
        if self.law.options.get("variant", "") == "literal":
            return -k["k1"] * _sig(s, sp.Rational(1, 2)) - rho * sp.sign(s), None, "Eq. (17) as printed"
        return -k["k1"] * _sig(s, sp.Rational(1, 2)) - k["k2"] * s + w, -rho * sp.sign(s), "adaptive MSTA1 of Table 1 (Eqs. 17-18)"

    def gain_range(self, values) -> dict:
        """rho_hat in [0, rho_max]: Eq. (18) from rho_hat(0) = 0 with the input theta |s| >= 0, clipped at rho_max."""
        return {"rho_hat": (0.0, values["rho_max"])}


class ASTAAnalysis(FONTSMAnalysis):
    """ASTA-FONTSM: adaptive STA of Table 1 (Eqs. 19-21), or Eq. (19) as printed (option variant)."""

    def paper_form(self, g, S):
        s, w = S["s"], g.slot_symbols.get("omega")
        k1, k2 = g.tag_symbol("k1_hat"), g.tag_symbol("k2_hat")
        if self.law.options.get("variant", "") == "literal":
            return -k1 * _sig(s, sp.Rational(1, 2)) - k2 * sp.sign(s), None, "Eq. (19) as printed"
        return -k1 * _sig(s, sp.Rational(1, 2)) + w, -k2 * sp.sign(s), "adaptive STA of Table 1 (Eqs. 19-21)"

    def derive(self, g: StepGraph) -> dict:
        d = super().derive(g)
        if g.has_tag("k2_hat") and g.has_tag("k1_hat"):  # Eq. (21) as the law computes it, for the sampled map
            d["gain_laws"] = {"k2_hat": g.sympy("k2_hat", keep=["k1_hat"])}
        return d

    def gain_range(self, values) -> dict:
        """k1_hat in [k1_min, k1_max] (Eq. 20: it starts at k1_min and is driven back inside)."""
        return {"k1_hat": (values["k1_min"], values["k1_max"])}

    def gain_laws(self) -> dict:
        """k2_hat as the law computes it from k1_hat (Eq. 21), read off the graph."""
        return dict(self.derived.get("gain_laws", {}))


# --- the Section 3 reaching laws: the sampled map on ds/dt = u + xi ---------------------------------------------

REACH_XI_RATE = 3.0  # |d xi/dt| <= 3: Section 3 drives ds/dt = u + xi with xi = 3 sin t
REACH_S0 = 0.01  # where the map starts: near the band (from Section 3's s(0) = 10 it needs far more samples to settle)


class ReachingLawAnalysis(Analysis):
    """A Section 3 reaching law on ``ds/dt = u + xi`` (Table 1): its sampled super-twisting map.

    ``ds/dt`` is the plant's own (:class:`~smcgen.models.sliding_variable.SlidingVariable`, checked on its
    graph: ``ds/dt = u + xi``) with the law's output ``u`` (``s_ref = 0``, as in Section 3) and
    ``domega/dt = (omega_(k+1) - omega_k)/Ts`` read off the law's update.  No stability condition is
    stated here (the paper gives none for these laws); :meth:`sampled` gives the band and largest Ts.
    """

    def derive(self, g: StepGraph) -> dict:
        plant = self.plant
        x = ca.SX.sym("x", plant.nx)
        u = ca.SX.sym("u", plant.nu)
        dd = ca.SX.sym("d", plant.nd)
        th = ca.SX.sym("th", len(plant.params))
        f = plant.f(x, u, dd, th)
        form = plant.nx == 1 and plant.nu == 1 and plant.nd == 1 and ca.is_equal(ca.simplify(f - u - dd), ca.SX(0.0), 4)
        s, xi = g.sym("s"), sp.Symbol("xi", real=True)
        sub = {g.sym("s_ref"): 0} if "s_ref" in g.symbols else {}
        uo = g.sympy(g.outputs["u"]).subs(sub)
        w = g.slot_symbols.get("omega")
        wdot = sp.expand(g.sympy((g.next("omega") - g.slots["omega"].sym) / g.Ts).subs(sub)) if w is not None else None
        ev = Evidence(f"plant {plant.name}: ds/dt = u + xi (its graph)", bool(form), "symbolic",
                      differs="" if form else f"ds/dt = {f}")
        return {"sdot": sp.expand(uo + xi), "wdot": wdot, "s": s, "xi": xi, "omega": w, "ev_plant": ev}

    def conditions(self, values, assumptions=None):
        return []

    def sampled(self, values, assumptions=None):
        """The sampled map of ``(s, z = omega + xi)`` (docs/equations.md#sall-sampled-law), ``|d xi/dt|`` at 3 (Section 3)."""
        d = self.derived
        if d["omega"] is None or d["wdot"] is None or not d["ev_plant"].applies:
            return []
        z = sp.Symbol("z_omega", real=True)
        sd = sp.expand(d["sdot"].subs(d["omega"], z - d["xi"]))
        return [sampled_twisting_law("s", sd, d["wdot"], d["s"], z, values, self.law.Ts, REACH_S0, REACH_XI_RATE,
                                     "the plant's own ds/dt = u + xi with u held over Ts (exact under the zero-order hold "
                                     f"for xi held), |d xi/dt| <= {REACH_XI_RATE:g} at its worst (xi = 3 sin t, Section 3), "
                                     f"from s = {REACH_S0:g}", steps=20000)]


def tde_error(r, Mbar: float) -> np.ndarray:
    """xi_k = (H_k - H_hat_k)/Mbar, H_k = u_k - Mbar x''_k with x''_k the mean acceleration over sample k (from 10 ms on)."""
    Ts = r.t[1] - r.t[0]
    acc = np.diff(r.x[:, 1]) / Ts
    H = r["u"] - Mbar * acc
    xi = (H - r["H_hat"]) / Mbar
    return xi[int(round(0.01 / Ts)):]


# --- AFSTA-FONTSM: Appendix B ----------------------------------------------------------------------------------

class AFSTAAnalysis(FONTSMAnalysis):
    """AFSTA-FONTSM: Eqs. (9)-(13), (23)-(40) with A, k3_hat and the k1_hat floor read off the law."""

    def paper_form(self, g, S):
        s = S["s"]
        return (-g.tag_symbol("k1_hat") * _sig(s, sp.Rational(1, 2)) - g.sym("k2") * _sig(s, g.sym("p")) + g.tag_symbol("omega"),
                -(g.tag_symbol("k3_hat") / 2) * sp.sign(s), "FSTA with adaptive gains (Eqs. 8, 15, 23)")

    def derive(self, g: StepGraph) -> dict:
        d = super().derive(g)
        d["implicit"] = _afsta_implicit(g, self.law, d) if self.law.options.get("discretisation") == "implicit" else None
        S = d["S"]
        s, xi, psi = S["s"], S["xi"], S["psi"]
        k1h, k3h = g.tag_symbol("k1_hat"), g.tag_symbol("k3_hat")
        w_expr = d["omega_expr"]
        # Step 2: z = [sig(s)^(1/2), omega + xi], dz/dt = A z / (2 |z1|), computed on both sides of s = 0
        a = sp.Symbol("a_z", positive=True)
        z2 = sp.Symbol("z2", real=True)
        r = sp.Symbol("r", nonnegative=True)
        p = g.sym("p")
        A_sides = []
        for side in (1, -1):
            z1 = side * a
            sd = sp.expand(d["sdot"].subs(s, side * a**2))
            sd = sp.expand(sd.subs(w_expr, z2 - xi)) if w_expr.is_Symbol else sd
            wd = d["wdot"].subs(s, side * a**2) if d["wdot"] is not None else sp.nan
            wbar = sp.expand(2 * a * (wd + side * psi / 2))  # d(omega + xi)/dt = domega/dt + phi, |phi| <= L, psi = 2 phi sign(s)
            A12, A22 = sp.diff(sd, z2), sp.diff(wbar, z2)
            A11 = sp.powsimp(sp.expand((sd - A12 * z2) / z1), force=True)
            A21 = sp.powsimp(sp.expand((wbar - A22 * z2) / z1), force=True)
            A_sides.append(sp.Matrix([[A11, A12], [A21, A22]]).subs(a ** (2 * p - 1), r))
        A = A_sides[0]
        sides_ok = sp.expand(A_sides[0] - A_sides[1]) == sp.zeros(2, 2)
        stray = A.free_symbols - {r, psi, k1h, k3h} - {g.sym(n) for n in self.law.params.names}
        ev_A = Evidence("dz/dt = A z / (2|z1|) with A free of z (Eq. 30, both signs of s)", sides_ok and not stray, "symbolic",
                        differs="" if sides_ok and not stray else (f"A depends on {', '.join(sorted(map(str, stray)))}" if stray
                                                                  else "A differs between s > 0 and s < 0"),
                        detail=f"A = {sp.sstr(A)}")
        lam = sp.Symbol("lambda", positive=True)
        eps, k2, eps1, L = g.sym("eps"), g.sym("k2"), g.sym("eps1"), sp.Symbol("L", positive=True)
        k1 = sp.Symbol("k1", positive=True)
        k3 = sp.Symbol("k3", real=True)
        A = A.subs({k1h: k1, k3h: k3})
        P = sp.Matrix([[lam + 4 * eps**2, -2 * eps], [-2 * eps, 1]])  # Eq. (32), the paper's choice
        Q = sp.expand(-(A.T * P + P * A))
        Q11p = 2 * k1 * lam + 4 * eps * (2 * eps * k1 - k3) + 2 * (lam + 4 * eps**2) * k2 * r + 4 * eps * psi
        Q12p = k3 - 2 * eps * k1 - 2 * eps * k2 * r - lam - 4 * eps**2 - psi
        residual34 = sp.expand(Q - sp.Matrix([[Q11p, Q12p], [Q12p, 4 * eps]]))
        # Eq. (10) = Eq. (35): k3_hat of the law as a function of k1_hat
        k3_law = g.sympy("k3_hat", keep=["k1_hat"]).subs(k1h, k1)
        ev_k3 = prove_form(g, "k3_hat = 2 eps k1_hat + 2 eps k2 eps1^(p - 1/2) (Eqs. 10, 35)", "k3_hat",
                           2 * eps * k1h + 2 * eps * k2 * eps1 ** (p - sp.Rational(1, 2)), keep=["k1_hat"])
        R = eps1 ** (p - sp.Rational(1, 2))
        delta = sp.Symbol("delta")
        eq11 = ((-lam * k2 * eps1 ** (p - sp.Rational(1, 2)) - (4 * L + 1) * eps) / (lam * (1 - delta))
                + (-lam - 4 * eps**2 - 2 * L) ** 2 / (8 * eps * lam * (1 - delta)))
        # p fixed at generation (option powers) is a number in the derived forms; its name stays an (unused) argument
        syms = dict(lam=lam, eps=eps, k1=k1, k2=k2, eps1=eps1, L=L, p=p if isinstance(p, sp.Symbol) else sp.Symbol("p", positive=True),
                    r=r, psi=psi, k3=k3, delta=delta)
        if not ev_A.applies:
            d.update({"A": A, "ev_A": ev_A, "P": P, "detP": sp.simplify(P.det()), "Q": Q, "residual34": residual34,
                      "k3_law": k3_law, "ev_k3": ev_k3, "proof_ok": False, "eq11": eq11, "vertices": None, "vertices_pd": None,
                      "ev_proof": Evidence("vertex argument", False, differs=ev_A.differs),
                      "ev_floor": self._floor_evidence(g), "symbols": syms,
                      "red": ReachingResult(None, {}, Evidence("Step 1 reaching", False, differs=ev_A.differs), d["sdot"], eps1)})
            return d
        M = (Q - 2 * eps * sp.eye(2)).subs(k3, k3_law)
        detM = sp.expand(M.det())
        slope_k1 = sp.expand(sp.diff(detM, k1))
        curv_k1 = sp.expand(sp.diff(detM, k1, 2))
        Hs = sp.hessian(detM, (r, psi))
        gvec = sp.Matrix([sp.diff(M[0, 1], r), sp.diff(M[0, 1], psi)])
        hessian_residual = sp.expand(Hs + 2 * gvec * gvec.T)
        # det is affine in k1 (curvature 0, proved above): the vertex threshold is the root of the line
        vertices = {(rv, pv): -detM.subs({r: rv, psi: pv, k1: 0}) / slope_k1 for rv in (0, R) for pv in (-2 * L, 2 * L)}
        detQ = sp.expand(Q.subs(k3, k3_law).det())
        slope_q = sp.expand(sp.diff(detQ, k1))
        affine_q = sp.expand(sp.diff(detQ, k1, 2)) == 0
        vertices_pd = {(rv, pv): -detQ.subs({r: rv, psi: pv, k1: 0}) / slope_q for rv in (0, R) for pv in (-2 * L, 2 * L)}
        proof_ok = (sp.expand(M[1, 1] - 2 * eps) == 0 and sp.expand(slope_k1 - 4 * eps * lam) == 0 and curv_k1 == 0
                    and hessian_residual == sp.zeros(2, 2) and affine_q and not slope_q.has(k1))
        ev_proof = Evidence("(Q - 2 eps I)_22 = 2 eps, det affine in k1 with slope 4 eps lam, concave in (r, psi) (vertex argument)",
                            proof_ok, "symbolic", differs="" if proof_ok else f"d det/dk1 = {sp.sstr(slope_k1)}, d2 det/dk1^2 = {sp.sstr(curv_k1)}")
        if not proof_ok:
            vertices, vertices_pd = None, None
        # the k1_hat floor the adaptive law (Eq. 9) keeps: k_m - Ts eta1/sqrt 2, sampled on the law's own update
        ev_floor = self._floor_evidence(g)
        # Step 1: |s| > eps1, the worst case over |omega + xi| <= omega_bar_max and k1_hat >= floor
        wb = sp.Symbol("omega_bar_max", nonnegative=True)
        floor = sp.Symbol("k1_floor", positive=True)
        wsym = sp.Symbol("omega_bar", real=True)
        sd1 = d["sdot"].subs(w_expr, wsym - xi) if w_expr.is_Symbol else d["sdot"]
        params = [g.sym(n) for n in self.law.params.names]
        red = reaching(sd1, s, [Bounded(wsym, wb), Bounded(k1h, lo=floor, hi=sp.oo)], eps1, allowed=params + [wb, floor],
                       what="s ds/dt <= -eta |s| for |s| > eps1 (Step 1)")
        d.update({"A": A, "ev_A": ev_A, "P": P, "detP": sp.simplify(P.det()), "Q": Q, "residual34": residual34, "k3_law": k3_law,
                  "ev_k3": ev_k3, "M": M, "proof_ok": proof_ok, "ev_proof": ev_proof, "vertices": vertices, "vertices_pd": vertices_pd, "eq11": eq11,
                  "ev_floor": ev_floor, "red": red, "symbols": syms})
        return d

    def _p_evidence(self) -> Evidence:
        """P of Eq. (32) with the law's eps: det P = lam and P11 = lam + 4 eps^2, both positive for lam > 0 (SymPy)."""
        d = self.derived
        lam = d["symbols"]["lam"]
        P = d["P"]
        ok = sp.simplify(d["detP"] - lam) == 0 and bool(sp.simplify(P[0, 0]).is_positive) and P[1, 1] == 1
        return Evidence("P = [[lam + 4 eps^2, -2 eps], [-2 eps, 1]] > 0 for lam > 0 (Eq. 32, SymPy)", ok, "symbolic",
                        differs="" if ok else f"det P = {sp.sstr(d['detP'])}, P11 = {sp.sstr(P[0, 0])}",
                        detail=f"det P = {sp.sstr(d['detP'])}, P11 = {sp.sstr(P[0, 0])}")

    def _floor_evidence(self, g: StepGraph) -> Evidence:
        """k1_hat(k) >= k_m - Ts eta1/sqrt 2 for every k: the update keeps the set (sampled at random |s|, k1_hat)."""
        law = self.law
        sv = ca.SX.sym("s_free")
        nxt = rewrite(g.next("k1_hat"), [(g.tag("s"), sv)])
        k1 = g.slots["k1_hat"].sym
        f = ca.Function("k1_next", [k1, sv, g.step.p_vec], [nxt])
        vals = law.resolve()
        P = law.pvec(vals)
        floor = vals["k_m"] - law.Ts * vals["eta1"] / math.sqrt(2.0)

        def pred(n):
            rng = np.random.default_rng(7)
            K = floor + np.concatenate([np.zeros(n // 10), rng.exponential(1.0, n - n // 10)])
            S = vals["mu"] * rng.uniform(-4.0, 4.0, n)
            out = np.array(f.map(n)(K[None, :], S[None, :], np.tile(P[:, None], (1, n)))).ravel()
            return out >= floor - 1e-12 * abs(floor)

        return sampled_property("k1_hat stays >= k_m - Ts eta1/sqrt 2 (Eq. 9, one Euler step)", pred)

    # numbers -------------------------------------------------------------------------------------------------
    def k1_required(self, values: dict, a: dict, margin: bool = True) -> float:
        """Smallest k1 with mu_min(Q) >= 2 eps (``margin``) or Q > 0 on the whole box (max of the vertex thresholds)."""
        d = self.derived
        which = "vertices" if margin else "vertices_pd"
        if d[which] is None:
            return math.nan
        key = (id(d), which)
        if key not in _LAMBDAS:
            sy = d["symbols"]
            args = (sy["lam"], sy["eps"], sy["k2"], sy["eps1"], sy["L"], sy["p"])
            _LAMBDAS[key] = [sp.lambdify(args, v, "math") for v in d[which].values()]
        vals = (a["lam"], values["eps"], values["k2"], values["eps1"], a["L"], values["p"])
        return max(float(fn(*vals)) for fn in _LAMBDAS[key])

    def eq11_rhs(self, values: dict, a: dict) -> float:
        sy = self.derived["symbols"]
        return float(self.derived["eq11"].subs({sy["lam"]: a["lam"], sy["eps"]: values["eps"], sy["k2"]: values["k2"],
                                                sy["eps1"]: values["eps1"], sy["L"]: a["L"], sy["p"]: values["p"],
                                                sy["delta"]: a["delta"]}))

    def largest_L(self, values: dict, a: dict, k1: float) -> float:
        """Largest disturbance-derivative bound L for which k1 >= k1_req (bisection; inf if unbounded)."""
        lo, hi = 0.0, 1.0
        if self.k1_required(values, {**a, "L": 0.0}) > k1:
            return 0.0
        while self.k1_required(values, {**a, "L": hi}) <= k1:
            hi *= 2.0
            if hi > 1e9:
                return math.inf
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if self.k1_required(values, {**a, "L": mid}) <= k1:
                lo = mid
            else:
                hi = mid
        return lo

    def floor(self, values) -> float:
        return values["k_m"] - self.law.Ts * values["eta1"] / math.sqrt(2.0)

    def conditions(self, values, assumptions=None):
        a = AFSTA_ASSUMPTIONS.resolve("AFSTA-FONTSM assumptions", assumptions)
        d = self.derived
        sy = d["symbols"]
        facts = self.facts()
        loop = self.loop_check()
        base = loop.evidence + [d["ev_A"]]
        out = [relative_degree_check(facts), loop, tde_condition(values, facts)]
        lam, eps = a["lam"], values["eps"]
        out.append(CheckResult(
            "P_positive_definite", "P = [[lam + 4 eps^2, -2 eps], [-2 eps, 1]] > 0  <=>  lam > 0", "Eq. 32",
            sp.simplify(d["detP"] - sy["lam"]) == 0 and lam > 0, value=0.0, bound=float(lam),
            detail=f"SymPy: det P = {sp.sstr(d['detP'])}, P11 = {sp.sstr(d['P'][0, 0])} (both > 0 for lam > 0); lam = {lam:g}",
            latex=r"\det P=\lambda>0,\; P_{11}=\lambda+4\varepsilon^2>0", origin="paper",
            origin_detail="the paper's Lyapunov matrix (Eq. 32); lam assumed", assumed={"lam": lam},
            evidence=[self._p_evidence()]))
        out.append(CheckResult(
            "Q_matches_eq34", "Q = -(A^T P + P A), A derived from the law, equals the entries printed in Eq. (34)", "Eq. 30, 34",
            d["residual34"] == sp.zeros(2, 2) and d["ev_A"].applies,
            detail=f"derived A = {sp.sstr(d['A'])}; residual {d['residual34'].tolist()} (printed 'Q = A^T P + P A' has the sign slipped)",
            latex=r"Q=-(A^TP+PA)", origin="derived", origin_detail="A from the derived closed loop (Step 2, Eqs. 28-30)",
            evidence=base, paper="Q of Eq. (34)", paper_relation="equal" if d["residual34"] == sp.zeros(2, 2) else "differs"))
        kreq = self.k1_required(values, a)
        fl = self.floor(values)
        out.append(CheckResult(
            "Q_min_eig_ge_2eps",
            "mu_min(Q) >= 2 eps for all 0 <= |z1|^(2p-1) <= eps1^(p-1/2), |psi| <= 2L  <=>  k1_req <= k1_hat floor",
            "Eq. 34-36", bool(d["proof_ok"] and fl >= kreq), value=kreq, bound=fl,
            detail=("SymPy proof on the derived A and the law's k3_hat: (Q - 2 eps I)_22 = 2 eps; d det/dk1 = 4 eps lam > 0 "
                    "(affine in k1); Hessian of det in (r, psi) = -2 g g^T (concave) -> minimum at a vertex; k1_req = max of "
                    f"the vertex thresholds = {kreq:.6g} for eps = {eps:g}, k2 = {values['k2']:g}, eps1 = {values['eps1']:g}, "
                    f"p = {values['p']:g}, lam = {lam:g}, L = {a['L']:g} mm/s^3; k1_hat floor k_m - Ts eta1/sqrt 2 = {fl:.6g}"),
            latex=r"\mu_{\min}(Q)\ge 2\varepsilon \iff \hat k_1 \ge k_{1,req}", origin="derived",
            origin_detail="derived A, k3_hat of the law, the k1_hat floor of its adaptive law; assumptions L, lam",
            assumed={"L": a["L"], "lam": lam}, checked_along=TRAJECTORY, evidence=base + [d["ev_k3"], d["ev_floor"], d["ev_proof"]]))
        rhs11 = self.eq11_rhs(values, a)
        kpd = self.k1_required(values, a, margin=False)
        km = values["k_m"]
        out.append(CheckResult(
            "gain_condition_eq11", "RHS < k_m <= k1_hat, RHS = [-lam k2 eps1^(p-1/2) - (4L+1) eps]/(lam(1-delta)) + (lam + 4 eps^2 + 2L)^2/(8 eps lam (1-delta))",
            "Eq. 11", km > rhs11, value=rhs11, bound=float(km),
            detail=(f"printed condition with k1_hat >= k_m = {km:g}, lam = {lam:g}, delta = {a['delta']:g}, L = {a['L']:g}: "
                    f"RHS = {rhs11:.6g}, RHS (1 - delta) = {rhs11 * (1 - a['delta']):.6g}. Derived thresholds on the same box: "
                    f"Q > 0 needs k1 >= {kpd:.6g}, mu_min(Q) >= 2 eps needs k1 >= {kreq:.6g}; "
                    + ("Eq. (11) is weaker than the mu_min(Q) >= 2 eps requirement it is meant to secure" if rhs11 < kreq
                       else "Eq. (11) implies the mu_min(Q) >= 2 eps requirement")),
            latex=r"\hat k_1 > \frac{-\lambda k_2\varepsilon_1^{p-1/2}-(4L+1)\varepsilon}{\lambda(1-\delta)}+\frac{(\lambda+4\varepsilon^2+2L)^2}{8\varepsilon\lambda(1-\delta)}",
            origin="paper", origin_detail="Eq. (11) as printed (typo 'ek2' read as eps k2)",
            assumed={"L": a["L"], "lam": lam, "delta": a["delta"]}, evidence=base,
            paper="Eq. (11)", paper_relation=(f"(1 - delta) RHS = {rhs11 * (1 - a['delta']):.6g} vs the derived Q > 0 threshold {kpd:.6g} "
                                              f"(ratio {rhs11 * (1 - a['delta']) / kpd:.5f}); the derived mu_min(Q) >= 2 eps "
                                              f"threshold is {kreq:.6g}")))
        t0 = (math.sqrt(2.0) / values["eta1"]) * (rhs11 - a["k1_hat0"])
        out.append(CheckResult(
            "t0_bound_eq13", "t0 <= (sqrt 2 / eta1) [RHS of Eq. (11) - k1_hat(0)]", "Eq. 13", True, value=max(t0, 0.0),
            detail=(f"t0 <= {t0:.6g} s" + (" (negative: Eq. 11 already holds at t = 0, t0 = 0)" if t0 <= 0 else "")),
            latex=r"t_0\le\frac{\sqrt2}{\eta_1}\left[\ldots-\hat k_1(0)\right]", required=False, origin="paper",
            origin_detail="Eq. (13) as printed", assumed={"k1_hat0": a["k1_hat0"]}, evidence=[d["ev_floor"]]))
        fp = fixed_time_bound(values, a)
        fc = fixed_time_bound(values, a, corrected=True)
        out.append(CheckResult(
            "fixed_time_bound_eq12", "T_f <= 1/(k2(p-1)eps1^(p-1)) + (2/beta) V0(z(T1))^(1/2)", "Eq. 12, 37-40",
            bool(math.isfinite(fc["Tf"])), value=fc["Tf"],
            detail=(f"T1 = {fp['T1']:.6g} s, M = {fp['M']:.6g}, beta = eps sqrt(mu_min P)/mu_max P = {fp['beta']:.6g}; "
                    f"printed (-4 eps eps1^(1/2) M/...) T_f = {fp['Tf']:.6g} s; sign-corrected (+) T_f = {fc['Tf']:.6g} s "
                    "(a valid but very conservative bound: Step 1 alone allows T1 because k2 = 0.1 is small)"),
            latex=r"T_f\le\frac{1}{k_2(p-1)\varepsilon_1^{p-1}}+\frac{2}{\beta}V_0^{1/2}", required=False, origin="paper",
            origin_detail="Eq. (12) as printed and with the cross term's sign corrected", assumed={"L": a["L"], "lam": lam},
            evidence=base))
        Lmax = self.largest_L(values, a, fl)
        out.append(CheckResult(
            "largest_disturbance_bound", "largest L with the k1_hat floor >= k1_req (mu_min(Q) >= 2 eps)", "Eq. 23, 34-36", True,
            value=Lmax, detail=f"for lam = {lam:g}: L <= {Lmax:.6g} mm/s^3 keeps the proof's Step 2 valid with k1_hat >= {fl:.6g}",
            required=False, origin="derived", origin_detail="bisection on the derived vertex thresholds", assumed={"lam": lam},
            evidence=base + [d["ev_k3"], d["ev_floor"]]))
        out.append(self._step1(values, a))
        out.append(CheckResult(
            "eps_eta_relation_eq47", "eta2 = 2 eps eta1 (the choice of Eq. 47 that cancels zeta in Case 1)", "Eq. 46-48", True,
            value=2 * eps * values["eta1"], detail=f"implied eta2 = {2 * eps * values['eta1']:.6g}", required=False, origin="paper",
            origin_detail="Eq. (47) as printed", evidence=[d["ev_k3"]]))
        if d.get("implicit") is not None:
            out += implicit_afsta_conditions(self, values, a)
        return out

    def _step1(self, values, a) -> CheckResult:
        d = self.derived
        red = d["red"]
        ev = self.loop_check().evidence + [d["ev_floor"], red.evidence]
        if red.eta is None:
            return CheckResult("reaching_step1", "s ds/dt <= -eta |s| for |s| > eps1 (does not apply)", "Eq. 24-26", False,
                               detail=red.evidence.differs, origin="derived", evidence=ev)
        vals = {**values, "omega_bar_max": a["omega_bar_max"], "k1_floor": self.floor(values)}
        eta = numeric(red.eta, vals)
        wb = sp.Symbol("omega_bar_max", nonnegative=True)
        thr = sp.solve(sp.Eq(red.eta, 0), wb)
        thr_v = numeric(thr[0], vals) if thr else None
        return CheckResult(
            "reaching_step1", f"omega_bar_max < {_pretty(thr[0]) if thr else '?'}  (s ds/dt <= -({expr_text(red.eta)}) |s| for |s| > eps1)",
            "Eq. 24-26", eta > 0, value=a["omega_bar_max"], bound=thr_v, required=False,
            detail=(f"derived from ds/dt = {sp.sstr(d['sdot'])} with |omega + xi| <= omega_bar_max and k1_hat >= k1_floor = "
                    f"{self.floor(values):.6g}: eta = {eta:.6g}. The paper's Step 1 (d|s|/dt <= -k2 |s|^p) needs this bound "
                    "without stating it; reported, not required (the paper gives no value of the bound, omega_bar_max is "
                    "smcgen's assumption)"),
            origin="derived", origin_detail="worst case of the derived s ds/dt over |omega + xi| <= omega_bar_max, |s| > eps1",
            assumed={"omega_bar_max": a["omega_bar_max"]}, checked_along=TRAJECTORY, evidence=ev,
            paper="d|s|/dt <= -k2 |s|^p for |s| > eps1 (Eqs. 24-26)",
            paper_relation=self._step1_relation())

    def _step1_relation(self) -> str:
        """How the printed Step 1 (d|s|/dt <= -k2 |s|^p) relates to the derived ds/dt: the terms it drops, computed."""
        d = self.derived
        s = d["S"]["s"]
        syms = {x.name: x for x in d["sdot"].free_symbols}
        fixed = getattr(self.law, "fixed_params", {})
        k2 = syms.get("k2", sp.Symbol("k2", positive=True))
        p = sympy_const(fixed["p"]) if "p" in fixed else syms.get("p", sp.Symbol("p", positive=True))
        t = sp.Symbol("t_s", positive=True)
        rest = sp.expand((d["sdot"] + k2 * _sig(s, p)).subs(s, t))  # s > 0: d|s|/dt + k2 |s|^p
        rest = rest.subs(t, s)
        if rest == 0:
            return "same"
        return (f"differs: the printed step drops {expr_text(rest)} (s > 0) from d|s|/dt, "
                "which is <= 0 only under the bound above")

    def sampled(self, values, assumptions=None):
        """The sampled super-twisting map of (s, omega + xi) (docs/equations.md#sall-sampled-law), k1_hat at its floor."""
        a = AFSTA_ASSUMPTIONS.resolve("AFSTA-FONTSM assumptions", assumptions)
        d = self.derived
        if d.get("omega_expr") is None or d["wdot"] is None or not d["omega_expr"].is_Symbol:
            return []
        S, sy = d["S"], d["symbols"]
        z = sp.Symbol("z_omega", real=True)
        k1 = self.floor(values)
        k1h = next((x for x in d["sdot"].free_symbols if x.name == "k1_hat"), None)
        k3h = next((x for x in d["wdot"].free_symbols if x.name == "k3_hat"), None)
        k3 = float(d["k3_law"].subs({sy["k1"]: k1, **{x: values[x.name] for x in d["k3_law"].free_symbols if x.name in values}}))
        sub = {k1h: k1} if k1h is not None else {}
        sd = sp.expand(d["sdot"].subs(d["omega_expr"], z - S["xi"]).subs(sub))
        wd = d["wdot"].subs({k3h: k3} if k3h is not None else {})
        return [sampled_twisting_law("s", sd, wd, S["s"], z, values, self.law.Ts, 10.0 * values["eps1"], a["L"],
                                     "explicit Euler of the ultra-local model Mbar x'' + H = u with u held over Ts (the derived "
                                     f"ds/dt and domega/dt), k1_hat at its floor {k1:.6g}, k3_hat = {k3:.6g} (Eq. 10), "
                                     f"|d xi/dt| <= L = {a['L']:g} at its worst, from s = 10 eps1", steps=20000)]

    def reaching(self, values, assumptions=None):
        a = AFSTA_ASSUMPTIONS.resolve("AFSTA-FONTSM assumptions", assumptions)
        red = self.derived["red"]
        if red.eta is None:
            return None
        eta = numeric(red.eta, {**values, "omega_bar_max": a["omega_bar_max"], "k1_floor": self.floor(values)})
        return Reaching(["s"], [eta], [values["eps1"]], "s ds/dt <= -eta |s| (Step 1)")

    def bounds(self, values, assumptions=None):
        a = AFSTA_ASSUMPTIONS.resolve("AFSTA-FONTSM assumptions", assumptions)
        Mbar, Ts, e1 = values["Mbar"], self.law.Ts, values["eps1"]

        def dxi(run, law, v):
            return np.diff(tde_error(run, Mbar)) / Ts

        def wbar(run, law, v):
            xi = tde_error(run, Mbar)
            k0 = run["omega"].size - xi.size
            w = run["omega"][k0:] + xi
            return np.where(np.abs(run["s"][k0:]) > e1, w, np.nan)

        return super().bounds(values, assumptions) + [
            Bound("d xi/dt (TDE error rate)", a["L"], "mm/s^3", dxi, used_by="Q_min_eig_ge_2eps (L)"),
            Bound("omega + xi while |s| > eps1", a["omega_bar_max"], "mm/s^2", wbar, used_by="reaching_step1 (omega_bar_max)"),
        ] + ([Bound("xi (TDE error)", a["xi_max"], "mm/s^2", lambda run, law, v: tde_error(run, Mbar),
                    used_by="implicit_dead_zone_holds, residual_band (xi_max)")] if self.derived.get("implicit") is not None else [])


def fixed_time_bound(values: dict, a: dict, corrected: bool = False) -> dict:
    """T_f of Eq. (12) (printed '-' cross term, or '+' when ``corrected``), with T1, M, beta."""
    eps, k2, p, eps1, eta1, lam, L = (values["eps"], values["k2"], values["p"], values["eps1"], values["eta1"], a["lam"], a["L"])
    T1 = 1.0 / (k2 * (p - 1.0) * eps1 ** (p - 1.0))
    M = eps * (eta1 / math.sqrt(2.0)) * T1 + eps * k2 * eps1 ** (p - 0.5) + L
    ev = np.linalg.eigvalsh(np.array([[lam + 4 * eps**2, -2 * eps], [-2 * eps, 1.0]]))
    beta = eps * math.sqrt(ev[0]) / ev[1]
    cross = 4.0 * eps * math.sqrt(eps1) * M * T1
    V0 = (lam + 4 * eps**2) * eps1 + (M * T1) ** 2 + (cross if corrected else -cross)
    Tf = T1 + (2.0 / beta) * math.sqrt(V0) if V0 >= 0 else math.nan
    return {"T1": T1, "M": M, "beta": beta, "V0": V0, "Tf": Tf}


# --- AFSTA-FONTSM with the implicit FSTA step (docs/implicit.md) ---------------------------------------------------
#
# The derived closed loop of the implicit variant is ds/dt = R_impl(s_k, omega_k, k1_hat, k3_hat) + xi: R_impl is
# the law's backward-Euler FSTA step read off the graph (the TDE and the FONTSM manifold cancel the rest, as for
# the explicit form).  With the one-step model s_(k+1) = s_k + Ts R_impl (xi = 0) it must be the solution of
#
#     s_(k+1) + Ts k1_hat sig(s_(k+1))^(1/2) + Ts^2 (k3_hat / 2) Sgn(s_(k+1))  contains  z = s_k + Ts (omega_k - k2 sig(s_k)^p)
#
# and omega_(k+1) = omega_k - Ts (k3_hat / 2) v with v = clip(z / d, -1, 1), d = Ts^2 k3_hat / 2 (Eq. 8 at k+1).  That
# form is checked at sampled states against a bisection of the inclusion (independent of the graph); outside the
# dead zone |z| > d the step is Eq. (8)'s right-hand side at (s_(k+1), omega_(k+1)), sig(s)^p at k; inside it the
# model's s_(k+1) is 0 (deadbeat), so the plant ds/dt = R + xi leaves s_(k+1) = Ts xi_k, and the next z is
# Ts (xi_k - xi_(k-1)) + Ts (f_(k+1) - f_k) with f = -k2 sig(s)^p, |f_(k+1) - f_k| <= k2 p (Ts xi_max)^(p-1) Ts^2 L
# (p > 1, |s| <= Ts xi_max): the dead zone holds while L (1 + Ts k2 p (Ts xi_max)^(p-1)) < k3_hat / 2.

IMPLICIT_POINTS = 1000


def _afsta_implicit(g: StepGraph, law, d: dict) -> dict:
    """The implicit step's derived ds/dt (xi = 0) and domega/dt with the symbols they are functions of."""
    S = d["S"]
    k1h, k3h = g.tag_symbol("k1_hat"), g.tag_symbol("k3_hat")
    w = d["omega_expr"]
    sdot = d["sdot"].subs(S["xi"], 0)
    wdot = d["wdot"] if d["wdot"] is not None else sp.nan
    args = (S["s"], w, k1h, k3h)
    stray = sorted(x.name for x in (sdot.free_symbols | sp.sympify(wdot).free_symbols) - set(args)
                   - {g.sym(n) for n in law.params.names})
    return {"sdot": sdot, "wdot": wdot, "args": args, "stray": stray, "xi_coeff": sp.expand(sp.diff(d["sdot"], S["xi"])),
            "k3_law": g.sympy("k3_hat", keep=["k1_hat"]), "k1h": k1h}


def _sigf(x: float, a: float) -> float:
    return math.copysign(abs(x) ** a, x) if x != 0.0 else 0.0


def implicit_one_step(an, values: dict, points: int = IMPLICIT_POINTS, seed: int = 3) -> tuple[list, dict]:
    """Evidence that the derived step is the backward-Euler FSTA step (module comment above), and the dead zone read off it.

    Returns ``([ev_form, ev_outside, ev_xi], facts)`` with facts ``zone`` (largest ``|z| / (Ts^2 k3_hat/2)`` mapped to ``s_(k+1) = 0``),
    ``inside`` / ``outside`` (points in each branch).
    """
    imp = an.derived["implicit"]
    h = an.law.Ts
    k2, p = float(values["k2"]), float(values["p"])
    sub = {x: values[x.name] for x in (imp["sdot"].free_symbols | sp.sympify(imp["wdot"]).free_symbols) if x.name in values}
    if imp["stray"] or not sp.sympify(imp["wdot"]).free_symbols:
        ev = Evidence("ds/dt of the implicit step is a function of (s, omega, k1_hat, k3_hat)", False, "symbolic",
                      differs=f"free symbols {', '.join(imp['stray']) or '(no domega/dt)'}")
        return [ev, ev, ev], {"zone": math.nan, "inside": 0, "outside": 0}
    f_s = sp.lambdify(imp["args"], imp["sdot"].subs(sub), "math")
    f_w = sp.lambdify(imp["args"], sp.sympify(imp["wdot"]).subs(sub), "math")
    k3_of = sp.lambdify([imp["k1h"]], imp["k3_law"].subs({x: values[x.name] for x in imp["k3_law"].free_symbols if x.name in values}), "math")
    rng = np.random.default_rng(seed)
    floor = an.floor(values)
    worst_form, worst_out, zone, n_in, n_out = 0.0, 0.0, 0.0, 0, 0
    for j in range(points):
        k1 = floor * (1.0 + rng.exponential(0.5))
        k3 = float(k3_of(k1))
        if j % 3 == 0:  # near the surface: the dead zone
            s, w = rng.normal() * 10.0 ** rng.uniform(-12, -7), rng.normal() * 10.0 ** rng.uniform(-8, -3)
        else:
            s, w = rng.normal() * 10.0 ** rng.uniform(-8, 1), rng.normal() * 10.0 ** rng.uniform(-4, 2)
        sd, wd = float(f_s(s, w, k1, k3)), float(f_w(s, w, k1, k3))
        c, dz = h * k1, h * h * k3 / 2.0
        z = s + h * (w - k2 * _sigf(s, p))
        s1 = s + h * sd
        scale = max(abs(s), h * abs(w), h * k2 * abs(s) ** p, dz)
        ref = solve_inclusion(1.0, c, dz, z)
        v = -2.0 * wd / k3
        bad_v = abs(v - min(max(z / dz, -1.0), 1.0)) > 1e-9  # the selected sign: Sgn(s+) as the inclusion fixes it
        worst_form = max(worst_form, abs(s1 - ref) / scale, 1.0 if bad_v else 0.0)
        if abs(s1) <= 1e-12 * scale:  # mapped onto the surface: |z| / (Ts^2 k3_hat/2) read off the step
            zone = max(zone, abs(z) / dz)
        if abs(z) <= dz:
            n_in += 1
        else:
            n_out += 1
            w1 = w + h * wd
            rhs = -k1 * _sigf(ref, 0.5) - k2 * _sigf(s, p) + w1  # Eq. (8) at (s_(k+1), omega_(k+1)), sig(s)^p at k
            mag = k1 * abs(ref) ** 0.5 + k2 * abs(s) ** p + abs(w1) + abs(s) / h
            ok_w = wd == -(k3 / 2.0) * math.copysign(1.0, ref) if ref != 0.0 else False
            worst_out = max(worst_out, abs(sd - rhs) / mag, 0.0 if ok_w else 1.0)
    tol = 1e-11
    ev_form = Evidence("the derived ds/dt (xi = 0) and domega/dt are the backward-Euler FSTA step: s_k + Ts ds/dt solves "
                       "s+ + Ts k1_hat sig(s+)^(1/2) + Ts^2 (k3_hat/2) Sgn(s+) contains z = s_k + Ts (omega_k - k2 sig(s_k)^p), "
                       "domega/dt = -(k3_hat/2) clip(z / (Ts^2 k3_hat/2))", worst_form <= tol and n_in > 0 and n_out > 0, "sampled",
                       points=points, max_deviation=worst_form,
                       differs="" if worst_form <= tol else f"largest residual {worst_form:.3g} against the bisection of the inclusion")
    ev_out = Evidence("outside the dead zone |z| > Ts^2 k3_hat/2 the step is Eq. (8) at (s_(k+1), omega_(k+1)) with sig(s)^p at k",
                      worst_out <= tol and n_out > 0, "sampled", points=n_out, max_deviation=worst_out,
                      differs="" if worst_out <= tol else f"largest deviation {worst_out:.3g} from Eq. (8) at k+1")
    xc = imp["xi_coeff"]
    ev_xi = Evidence("the TDE error enters ds/dt additively (d(ds/dt)/d xi = 1)", sp.simplify(xc - 1) == 0, "symbolic",
                     differs="" if sp.simplify(xc - 1) == 0 else f"d(ds/dt)/d xi = {sp.sstr(xc)}")
    return [ev_form, ev_out, ev_xi], {"zone": zone, "inside": n_in, "outside": n_out}


def implicit_reaching_run(an, values: dict, a: dict, steps: int = 20000) -> dict:
    """The derived implicit step iterated with the plant ds/dt = R + xi, |xi| <= xi_max, |d xi/dt| <= L (a triangle
    wave of slope L from xi = xi_max, its worst rate), k1_hat at its floor, from s = 10 eps1 and omega + xi = 0 (as the
    sampled super-twisting map starts): samples to the band Ts xi_max."""
    imp = an.derived["implicit"]
    h = an.law.Ts
    sub = {x: values[x.name] for x in (imp["sdot"].free_symbols | sp.sympify(imp["wdot"]).free_symbols) if x.name in values}
    f_s = sp.lambdify(imp["args"], imp["sdot"].subs(sub), "math")
    f_w = sp.lambdify(imp["args"], sp.sympify(imp["wdot"]).subs(sub), "math")
    k1 = an.floor(values)
    k3 = float(imp["k3_law"].subs({imp["k1h"]: k1, **{x: values[x.name] for x in imp["k3_law"].free_symbols if x.name in values}}))
    band = h * a["xi_max"]
    s, w, xi, slope = 10.0 * values["eps1"], -a["xi_max"], a["xi_max"], -a["L"]
    last_out = -1
    tail = 0.0
    for k in range(steps):
        sd, wd = f_s(s, w, k1, k3), f_w(s, w, k1, k3)
        s, w = s + h * (sd + xi), w + h * wd
        if not math.isfinite(s):
            return {"steps": math.inf, "band": math.inf, "bound": band, "k1": k1, "k3": k3}
        if abs(s) > band * (1.0 + 1e-9):
            last_out = k
        if k >= steps // 2:
            tail = max(tail, abs(s))
        xi += h * slope
        if abs(xi) >= a["xi_max"]:
            xi, slope = math.copysign(a["xi_max"], xi), -slope
    return {"steps": last_out + 2 if last_out < steps - 1 else math.inf, "band": tail, "bound": band, "k1": k1, "k3": k3}


def implicit_afsta_conditions(an, values: dict, a: dict) -> list[CheckResult]:
    """The derived conditions of AFSTA-FONTSM with the implicit FSTA step (module comment above)."""
    d = an.derived
    h = an.law.Ts
    evs, facts = implicit_one_step(an, values)
    base = an.loop_check().evidence[:1] + evs
    fl = an.floor(values)
    k3f = float(d["implicit"]["k3_law"].subs({d["implicit"]["k1h"]: fl, **{x: values[x.name] for x in d["implicit"]["k3_law"].free_symbols
                                                                         if x.name in values}}))
    dz = h * h * k3f / 2.0
    out = [CheckResult(
        "one_step_reaching", "s_(k+1) = 0 of the one-step model wherever |z| <= Ts^2 k3_hat/2 (dead zone read off the step)",
        "docs/equations.md#sall-implicit", all(e.applies for e in evs) and facts["zone"] <= 1.0 + 1e-9,
        value=facts["zone"], bound=1.0, relation="<=",
        detail=(f"largest |z| / (Ts^2 k3_hat/2) the step maps to s_(k+1) = 0 at the sampled points: {facts['zone']:.6g} "
                f"({facts['inside']} points in the dead zone, {facts['outside']} outside); Ts^2 k3_hat/2 = {dz:.6g} at the "
                f"k1_hat floor {fl:.6g}"),
        required=False, origin="derived", origin_detail="the derived closed loop of the law's graph at sampled states",
        evidence=base)]
    xi_max, L = a["xi_max"], a["L"]
    push = L * (1.0 + h * values["k2"] * values["p"] * (h * xi_max) ** (values["p"] - 1.0))
    out.append(CheckResult(
        "implicit_dead_zone_holds", "L (1 + Ts k2 p (Ts xi_max)^(p-1)) < k3_hat/2 (the sampled loop stays in the dead zone)",
        "docs/implicit.md", all(e.applies for e in evs) and push < k3f / 2.0, value=push, bound=k3f / 2.0,
        detail=(f"in the dead zone s_(k+1) = Ts xi_k and the next z = Ts (xi_k - xi_(k-1)) + Ts (f_(k+1) - f_k), "
                f"|z| <= Ts^2 L + Ts k2 p (Ts xi_max)^(p-1) Ts^2 L = Ts^2 ({push:.6g}); dead zone Ts^2 k3_hat/2 with k3_hat >= "
                f"{k3f:.6g} (Eq. 10 at the k1_hat floor {fl:.6g})"),
        origin="derived", origin_detail="the one-step form proved on the derived closed loop; assumptions xi_max, L",
        assumed={"xi_max": xi_max, "L": L}, checked_along=TRAJECTORY, evidence=base + [d["ev_k3"], d["ev_floor"]]))
    run = implicit_reaching_run(an, values, a)
    reached = math.isfinite(run["steps"]) and run["band"] <= run["bound"] * (1 + 1e-9)
    out.append(CheckResult(
        "residual_band", "|s| <= Ts xi_max once in the dead zone (xi = 0 in the one-step model)", "docs/equations.md#sall-implicit",
        all(e.applies for e in evs) and reached, value=run["band"], bound=run["bound"], relation="<=",
        detail=(f"Ts = {h:g} s: band Ts xi_max = {run['bound']:.6g}; the derived step iterated 20000 samples from s = 10 eps1 "
                f"with |xi| <= xi_max, |d xi/dt| = L: largest |s| over the last half {run['band']:.6g}"),
        required=False, origin="derived", origin_detail="the one-step form proved on the step; the derived step iterated",
        assumed={"xi_max": xi_max, "L": L}, evidence=base))
    out.append(CheckResult(
        "finite_step_reaching", "k_r samples from s = 10 eps1 to the band |s| <= Ts xi_max (the derived step iterated)",
        "docs/implicit.md", all(e.applies for e in evs) and reached, value=float(run["steps"]),
        detail=(f"informational: k1_hat at its floor {run['k1']:.6g}, k3_hat = {run['k3']:.6g}, xi a triangle wave of slope "
                f"L = {L:g} from xi = xi_max = {xi_max:g}, omega + xi = 0 at the start: |s| <= Ts xi_max from sample "
                f"{run['steps']} on (a gap omega + xi != 0 closes at k3_hat/2 - L = {run['k3'] / 2 - L:.6g} per second "
                "outside the dead zone, where |v| = 1)"),
        required=False, origin="derived", origin_detail="the derived closed loop of the law's graph, iterated",
        assumed={"xi_max": xi_max, "L": L}, evidence=base))
    return out
