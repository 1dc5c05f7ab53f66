"""Stability analysis of the seed-002 laws, derived from each law's step graph and its design model.

The design model (default: the single-track model of Eq. 8) is ``dX/dt = f(X, U, 0) + G`` with the
lumped disturbance ``G`` (everything the design model does not capture, e.g. the four-wheel truth's
tyres and the bumps).  :mod:`smcgen.core.analysis` reads the law's CasADi step -- the sliding
variables ``s``, ``Xi``, the fractional derivatives, ``Omega1``, ``Omega2`` and their integral, the
adaptive ``sigma1``, ``sigma2``, the MFNN estimate, the control ``U`` -- and forms the
continuous-time closed loop in SymPy per channel:

* ``ds_i/dt = Xi_i (dX_i/dt - dX_r,i/dt) + tau_i D^rho e_i`` (``d s_i / d e_i = Xi_i`` is proved on
  both sides of ``e_i = 0``, ``d/dt D^(rho-1) e = D^rho e`` by the law's next-order GL operator on a
  window of the same signal), ``dX/dt = f(X, U, 0) + G`` with ``U`` the law's control and ``f`` the
  design model's own graph.  The inverse system cancels exactly: FST-SMC gives Eq. (25),
  ``ds/dt = -sigma1 Omega1 - sigma2 int Omega2 + Xi (G - G_hat)``; DTSMC ``ds/dt = -K1 s - K2 tanh(s/phi_b)
  + Xi G``; TSMC (diagonal inverse) leaves the input coupling as a lumped term (derived, shown);
* Theorem 1: ``M = [Omega1(s), -sigma2 int Omega2]`` and ``dM/dt = Omega1'(s) J M`` with ``J`` computed
  from the derived ``ds/dt`` (G = G_hat, the theorem's setting) and ``Omega2 = Omega1' Omega1`` proved on
  the law's own Omega1 and Omega2; then ``Qm = -(J^T Pm + Pm J)`` against Eq. (29), ``sigma2`` of the
  law (Eq. 30) substituted, Eq. (31) solved for sigma1; the floor of sigma1 is sampled on the law's
  adaptation rule;
* the baselines' reaching condition from the worst case over ``|lumped_i| <= d_max_i`` outside the
  boundary layer ``|s_i| > phi_b``;
* Theorem 2: the learning law of the output weights read off the law; the sampled learning loop
  ``Ts (tau_w ||r||^2)^0.5 < 1`` with ``||r||^2`` of the law's own rule outputs at e = 0 (the step
  iterated to its fixed point).

The decoupling condition comes from :func:`smcgen.core.decoupling.analyse_decoupling` of the design model.
"""
from __future__ import annotations

import functools
import math

import casadi as ca
import numpy as np
import sympy as sp

from smcgen.core.analysis import (Analysis, Bound, Bounded, ContinuousModel, Reaching, StepGraph, combine, lumped_split,
                                  nonzero_witness, numeric, prove_form, reaching, sampled_property, sampled_sign_law, sampled_twisting_law,
                                  threshold_relation)
from smcgen.core.decoupling import analyse_decoupling, declared_box, prove_nonsingular
from smcgen.core.law import CheckResult, Evidence
from smcgen.core.params import Param, ParamSet, nonnegative, positive
from smcgen.core.translate import rewrite, to_sympy
from smcgen.laws.blocks.gl import gl_evidence

__all__ = ["decoupling_facts", "decoupling_range", "decoupling_check", "pm_evidence", "closed_loop", "simplify_terms", "design_theta_sx",
           "lumped_G", "tag_along", "FSTSMCAnalysis", "TSMCAnalysis"]

NFP = "not from paper"
ASSUMPTIONS = ParamSet(
    [
        Param("s0_1", 0.01, unit="rad", doc="initial sliding variable, channel 1 (for the Eq. 35 bound)", symbol="s(0)", eq="Eq. 35", conditions=(nonnegative(),), source=NFP),
        Param("s0_2", 0.05, unit="rad/s", doc="initial sliding variable, channel 2", symbol="s(0)", eq="Eq. 35", conditions=(nonnegative(),), source=NFP),
        Param("varsigma", 1.0, unit="-", doc="weights varsigma_i of the gain errors in V2", symbol="varsigma_i", eq="Eq. 49", conditions=(positive(),), source=NFP),
        Param("g_max_1", 0.2, unit="rad/s", doc="bound on |Xi_1 (G_1 - G_hat_1)| (the implicit form's residual band Ts g_max_1)", symbol="g_max", eq="docs/implicit.md", conditions=(nonnegative(),), source=NFP),
        Param("g_max_2", 0.2, unit="rad/s^2", doc="bound on |Xi_2 (G_2 - G_hat_2)|", symbol="g_max", eq="docs/implicit.md", conditions=(nonnegative(),), source=NFP),
        Param("g_rate_1", 0.2, unit="rad/s^2", doc="bound on |d/dt Xi_1 (G_1 - G_hat_1)| (the implicit form's dead zone)", symbol="g_rate", eq="docs/implicit.md", conditions=(nonnegative(),), source=NFP),
        Param("g_rate_2", 0.2, unit="rad/s^3", doc="bound on |d/dt Xi_2 (G_2 - G_hat_2)|", symbol="g_rate", eq="docs/implicit.md", conditions=(nonnegative(),), source=NFP),
    ]
)
BASE_ASSUMPTIONS = ParamSet(
    [
        Param("d_max_1", 0.2, unit="rad/s", doc="bound on the lumped term of ds1/dt (Xi G, and the input coupling for TSMC)", symbol="d_max", eq="docs/equations.md#s002-baselines", conditions=(nonnegative(),), source=NFP),
        Param("d_max_2", 0.2, unit="rad/s^2", doc="bound on the lumped term of ds2/dt", symbol="d_max", eq="docs/equations.md#s002-baselines", conditions=(nonnegative(),), source=NFP),
    ]
)
TRAJECTORY = "smcgen run: table fomr_trajectory"


def _pretty(e) -> str:
    return sp.sstr(e).replace("/", " / ")


def decoupling_facts(plant) -> dict:
    """The decoupling analysis of ``plant`` (:func:`~smcgen.core.decoupling.analyse_decoupling`) as the facts the conditions use."""
    res = analyse_decoupling(plant)
    return {"determinant": res.determinant, "det_factors": res.det_factors, "decouplable": res.decouplable,
            "reason": res.reason, "relative_degrees": res.relative_degrees, "det_nominal": res.det_nominal}


def decoupling_range(plant, values) -> tuple[object, str]:
    """det D of ``plant`` over its declared ranges (:func:`smcgen.core.decoupling.declared_box`), the
    parameters at the law's ``values`` where the names agree, else at the plant's defaults
    (docs/equations.md#sall-analysis-round-two).  Returns ``(BoxProof or None, where the box comes from)``;
    None when the plant declares no range (the condition is then a local one)."""
    declared = declared_box(plant)
    if not declared:
        return None, ""
    box = {n: r for n, (r, _) in declared.items()}
    defaults = plant.params.defaults()
    box.update({n: (float(values[n]), float(values[n])) for n in plant.params.names if n in values and values[n] != defaults[n]})
    proof = prove_nonsingular(plant, box, max_boxes=20000, samples=2000)
    return proof, "; ".join(f"{n} in [{r[0]:g}, {r[1]:g}] ({src})" for n, (r, src) in declared.items())


def decoupling_check(law, res: dict, values) -> CheckResult:
    """The condition that the design model's inverse system exists (det D != 0, sum alpha <= n; Eqs. 12-13)
    at the law's parameters ``values``, det D bounded away from 0 over the model's declared ranges
    (:func:`decoupling_range`; at the nominal point only, and then local, where none is declared).
    """
    det = res["determinant"]
    sub = {s: values[s.name] for s in (det.free_symbols if det is not None else ()) if s.name in values}
    dv = float(det.subs(sub)) if det is not None and not (det.free_symbols - set(sub)) else res["det_nominal"]
    ok = bool(res["decouplable"] and dv is not None and dv != 0.0 and math.isfinite(dv))
    proof, where = decoupling_range(law.plant, values) if ok else (None, "")
    worst = dv
    if proof is not None:  # the value: the det nearest 0 on the box (proved), or a witness of the opposite sign
        ok = ok and proof.proved
        if not proof.proved and proof.witness:
            worst = proof.witness["det"]
        elif proof.proved and math.isfinite(proof.min_abs_det):
            worst = proof.sign * proof.min_abs_det
        where = f"; over {where}: {proof.text()}"
    elif ok:
        where = "; at the nominal point only (the design model declares no range): a local condition"
    return CheckResult(
        "decoupling", "det D != 0 and sum alpha <= n (inverse system exists, Eq. 13)", "Eq. 12-13", ok, value=worst,
        detail=(f"design model {law.plant.name}: alpha = {res['relative_degrees']}, det D = {sp.sstr(det)}; "
                + (f"singular where {' or '.join(f + ' = 0' for f in res['det_factors'])}; " if res["det_factors"] else "")
                + f"at the law's nominal parameters det D = {dv:.6g}" + where),
        origin="derived", origin_detail=f"design model {law.plant.name} (smcgen.core.decoupling.analyse_decoupling"
                                        + (", prove_nonsingular over the declared ranges)" if proof is not None else "; local)"),
        evidence=[Evidence("decoupling matrix of the design model", res["decouplable"], "symbolic",
                           differs="" if res["decouplable"] else res["reason"])])


def pm_evidence(d: dict) -> Evidence:
    """Pm of Eq. (27): det Pm = P and Pm22 = 1 (SymPy), so Pm > 0 exactly when P > 0."""
    _s1, _s2, P, _Q = d["symbols"]
    Pm = d["Pm"]
    ok = sp.simplify(d["detPm"] - P) == 0 and Pm[1, 1] == 1
    return Evidence("Pm = [[P + Q^2, -Q], [-Q, 1]]: det Pm = P, Pm22 = 1 (Eq. 27, SymPy)", ok, "symbolic",
                    differs="" if ok else f"det Pm = {sp.sstr(d['detPm'])}", detail=f"det Pm = {sp.sstr(d['detPm'])}")


# --- the closed loop ------------------------------------------------------------------------------------------

def closed_loop(g: StepGraph, law, keep) -> dict:
    """ds_i/dt of both channels (SymPy), the evidence it rests on and the symbols."""
    plant = law.plant
    cm = ContinuousModel(g, keep)
    X = [g.sym("beta"), g.sym("gamma")]
    Xr = [g.sym("beta_r"), g.sym("gamma_r")]
    Xrd = [g.sym("beta_r_dot"), g.sym("gamma_r_dot")]
    G = [sp.Symbol("G_1", real=True), sp.Symbol("G_2", real=True)]
    Xi = g.tag_symbol("Xi")
    s = g.tag_symbol("s")
    ev = []
    # d s_i / d e_i = Xi_i on both sides of e_i = 0 (the terminal term of Eq. 17 and Xi of Eq. 19)
    frac = g.has_tag("D_int")
    a = sp.Symbol("a_e", positive=True)
    s_tr = g.sympy("s", keep=["D_int"] if frac else [])
    xi_tr = g.sympy("Xi")
    ok = True
    for i in range(2):
        for side in (1, -1):
            sub = {X[i]: Xr[i] + side * a}
            ds = side * sp.diff(s_tr[i].subs(sub), a)
            if sp.expand(sp.powsimp(ds - xi_tr[i].subs(sub), force=True)) != 0:
                ok = False
    ev.append(Evidence("d s_i/d e_i = Xi_i on both sides of e_i = 0 (Eqs. 17, 19)", ok, "symbolic",
                       differs="" if ok else "Xi is not the derivative of the surface's terminal part"))
    if frac:
        o = law.options
        for i in range(2):
            for tag, slot, order in (("D_int", f"De_int{i + 1}_hist", o["rho"] - 1.0), ("D_frac", f"De_frac{i + 1}_hist", o["rho"])):
                ev.append(gl_evidence(_ElementGraph(g, tag, i), tag, g.tag("e")[i], slot, order, o["L"],
                                      f"{tag}[{i}] = D^{order:g} e_{i + 1} by Grunwald-Letnikov, memory {o['L']}"))
    sdot = []
    Ueq = g.sympy("U", keep=keep)
    us = ca.SX.sym("U_free", 2)
    Usym = [sp.Symbol("U_0", real=True), sp.Symbol("U_1", real=True)]
    theta = design_theta_sx(g, plant)
    xs = ca.vertcat(*[g.step.inp[s_.name] for s_ in plant.states])
    f_sx = plant.f(xs, us, ca.DM(list(plant.d_nominal)), theta)
    f_tr = to_sympy(f_sx, g.replacements(extra=[(us, Usym)]))
    for i in range(2):
        sdi = Xi[i] * (f_tr[i] + G[i] - Xrd[i])
        if frac:
            Dint = g.tag_symbol("D_int")[i]
            sdi += sp.diff(s_tr[i], Dint) * g.tag_symbol("D_frac")[i]
            stray = s_tr[i].free_symbols - {X[i], Xr[i], Dint} - {g.sym(n) for n in law.params.names}
        else:
            stray = s_tr[i].free_symbols - {X[i], Xr[i]} - {g.sym(n) for n in law.params.names}
        if stray:
            ev.append(Evidence(f"s_{i + 1} depends only on e_{i + 1}", False, differs=f"terms in {', '.join(map(str, stray))}"))
        sdi = sp.expand(sdi.subs(dict(zip(Usym, Ueq))))
        sdot.append(simplify_terms(sdi, {g.sym(n) for n in law.params.names}))
    return {"sdot": sdot, "evidence": cm.evidence + ev, "G": G, "Xi": Xi, "s": s, "X": X, "Xr": Xr, "cm": cm,
            "decoupling": decoupling_facts(plant)}


class _ElementGraph:
    """A view of a StepGraph where tag ``name`` is element ``i`` of the original vector tag."""

    def __init__(self, g, name, i):
        self._g, self._name, self._i = g, name, i

    def tag(self, name):
        ex = self._g.tag(name)
        return ex[self._i] if name == self._name else ex

    def __getattr__(self, k):
        return getattr(self._g, k)


def simplify_terms(e, params=()) -> sp.Expr:
    """Over a common denominator, then grouped by the monomials in the non-parameter quantities with
    each coefficient (a function of the parameters) cancelled: B D^-1 = I cancels here."""
    num, den = sp.fraction(sp.cancel(sp.together(e)))
    terms = [sp.cancel(t / den) for t in sp.Add.make_args(sp.expand(num))]
    groups: dict = {}
    for t in terms:
        c, m = t.as_independent(*[x for x in t.free_symbols if x not in params], as_Add=False)
        groups[m] = groups.get(m, 0) + c
    return sp.Add(*[sp.factor(sp.cancel(c)) * m for m, c in groups.items()])


def design_theta_sx(g: StepGraph, plant) -> ca.SX:
    """The design model's parameter vector as SX: the law's parameter symbols where it has them, the
    plant's defaults otherwise.
    """
    defaults = plant.params.defaults()
    names = set(g.law.params.names)
    return ca.vertcat(*[g.step.p[n] if n in names else ca.SX(float(defaults[n])) for n in plant.params.names])


def _design_f(law, values):
    """dX/dt of the design model at U, d nominal, the law's nominal parameters (numeric CasADi function)."""
    plant = law.plant
    x, u = ca.SX.sym("x", plant.nx), ca.SX.sym("u", plant.nu)
    th = np.array([values[n] if n in values else plant.params.defaults()[n] for n in plant.params.names], dtype=float)
    return ca.Function("f", [x, u], [plant.f(x, u, ca.DM(list(plant.d_nominal)), th)])


def lumped_G(run, law, values) -> np.ndarray:
    """G_k = (X(k+1) - X(k))/Ts - f(X(k), U(k), 0): the disturbance the design model leaves, per sample (N-1, 2)."""
    f = _design_f(law, values)
    X = np.column_stack([run["beta"], run["gamma"]])
    U = np.column_stack([run["delta_f"], run["M_z"]])
    n = X.shape[0] - 1
    F = np.array(f.map(n)(X[:-1].T, U[:-1].T)).T
    return (X[1:] - X[:-1]) / law.Ts - F


def tag_along(run, law, values, name: str) -> np.ndarray:
    """A tag that depends on the inputs only (no memory), along a run (N, size)."""
    f = law.built().function_of([law.tag(name).expr], "tag")
    W = np.column_stack([run[s_.name] for s_ in law.inputs])
    N = W.shape[0]
    Z = np.tile(law.initial_state(values), (N, 1))
    P = np.tile(law.pvec(values), (N, 1))
    return np.array(f.map(N)(Z.T, W.T, P.T)).T


# --- FST-SMC -------------------------------------------------------------------------------------------------

class FSTSMCAnalysis(Analysis):
    """FST-SMC + MFNN: Eq. (25), Theorem 1 (Eqs. 26-35), Theorem 2 (Eqs. 49-58) from the law graph."""

    def derive(self, g: StepGraph) -> dict:
        law = self.law
        keep = ["Xi", "s", "D_frac", "Omega1", "I_Omega2", "sigma2", "G_hat", "sigma1"]
        d = closed_loop(g, law, keep)
        sdot, G, Xi, _s = d["sdot"], d["G"], d["Xi"], d["s"]
        Gh = g.tag_symbol("G_hat") if law.options.get("mfnn", True) else [sp.Integer(0), sp.Integer(0)]
        O1, I2, sg1, sg2 = (g.tag_symbol(n) for n in ("Omega1", "I_Omega2", "sigma1", "sigma2"))
        exp25 = [Xi[i] * (G[i] - Gh[i]) - sg1[i] * O1[i] - sg2[i] * I2[i] for i in range(2)]
        ok25 = all(sp.expand(sdot[i] - exp25[i]) == 0 for i in range(2))
        ev25 = Evidence("ds/dt = -sigma1 Omega1 - sigma2 int Omega2 + Xi (G - G_hat) (Eq. 25)"
                        + ("" if law.options.get("mfnn", True) else ", G_hat = 0 (no MFNN)"), ok25, "symbolic",
                        differs="" if ok25 else "ds/dt = " + "; ".join(sp.sstr(x) for x in sdot))
        # forms of the switching pieces on the law's own graph
        z1, z2, al = g.sym("zeta1"), g.sym("zeta2"), g.sym("alpha")
        ev = []
        s_sym = g.tag_symbol("s")
        om1 = g.sympy("Omega1", keep=["s"])
        om2 = g.sympy("Omega2", keep=["s"])
        ok_om1, ok_om2 = True, True
        a = sp.Symbol("a_s", positive=True)
        # a form already disproved (on one channel or side, or at one point by nonzero_witness) skips the expansions,
        # which are long where it does not hold (the implicit core's Omega1, Omega2 carry the backward-Euler step)
        for i in range(2):
            for side in (1, -1):
                o1 = om1[i].subs(s_sym[i], side * a)
                want = z1 * side * sp.sqrt(a) + z2 * side * a**al
                ok_om1 = ok_om1 and not nonzero_witness(o1 - want) and sp.expand(o1 - want) == 0
                if not ok_om2:
                    continue
                d1 = side * sp.diff(o1, a)  # dOmega1/ds on this side
                diff2 = om2[i].subs(s_sym[i], side * a) - d1 * o1
                ok_om2 = not nonzero_witness(diff2) and sp.expand(sp.powsimp(sp.expand(diff2), force=True)) == 0
        ev.append(Evidence("Omega1(s) = zeta1 sig(s)^0.5 + zeta2 sig(s)^alpha (Eq. 21)", bool(ok_om1), "symbolic",
                           differs="" if ok_om1 else sp.sstr(om1[0])))
        ev.append(Evidence("Omega2 = Omega1'(s) Omega1(s) (Eq. 22, both signs of s)", bool(ok_om2), "symbolic",
                           differs="" if ok_om2 else sp.sstr(om2[0])))
        cm = d.pop("cm")
        for i in range(2):
            cm.integrator(f"int_Omega2_{i + 1}", g.tag_symbol("Omega2")[i], f"int Omega2: int_Omega2_{i + 1}(k) = ... + Ts Omega2")
        ev += cm.evidence[-2:]
        P, Q = g.sym("P"), g.sym("Q")
        sig2_law = g.sympy("sigma2", keep=["sigma1"])
        ev_s2 = prove_form(g, "sigma2 = P + Q^2 + sigma1 Q (Eq. 30)", "sigma2", [P + Q**2 + sg1[i] * Q for i in range(2)],
                           keep=["sigma1"])
        # Theorem 1: M = [Omega1, -sigma2 I2], G = G_hat; J from the derived ds/dt
        M1, M2 = sp.symbols("M1 M2", real=True)
        Js = []
        for i in range(2):
            sd = sp.expand(sdot[i].subs({G[i]: Gh[i]}).subs({O1[i]: M1, I2[i]: -M2 / sg2[i]}))
            row1 = [sp.expand(sp.diff(sd, M1)), sp.expand(sp.diff(sd, M2))]
            rest = sp.expand(sd - row1[0] * M1 - row1[1] * M2)
            # d M2/dt = -sigma2 Omega2 = Omega1' (-sigma2 M1)  (sigma frozen, Omega2 = Omega1' Omega1)
            row2 = [-sg2[i], sp.Integer(0)]
            Js.append((sp.Matrix([row1, row2]), rest))
        s1, s2 = sp.symbols("sigma1 sigma2", positive=True)
        J = Js[0][0].subs({sg1[0]: s1, sg2[0]: s2})
        J_ok = all(sp.expand(Jm.subs({sg1[i]: s1, sg2[i]: s2}) - J) == sp.zeros(2, 2) and rest == 0 for i, (Jm, rest) in enumerate(Js))
        ev_J = Evidence("dM/dt = Omega1'(s) J M, J = [[-sigma1, 1], [-sigma2, 0]] from the derived ds/dt (Eq. 27)",
                        J_ok and ok25 and sp.expand(J - sp.Matrix([[-s1, 1], [-s2, 0]])) == sp.zeros(2, 2), "symbolic",
                        differs="" if J_ok else "ds/dt is not linear in (Omega1, int Omega2)", detail=f"J = {sp.sstr(J)}")
        Pm = sp.Matrix([[P + Q**2, -Q], [-Q, 1]])  # the paper's Lyapunov matrix
        Qm = sp.expand(-(J.T * Pm + Pm * J))
        eq29 = sp.Matrix([[2 * s1 * (P + Q**2) - 2 * s2 * Q, s2 - s1 * Q - P - Q**2], [s2 - s1 * Q - P - Q**2, 2 * Q]])
        resid29 = sp.expand(Qm - eq29)
        s2_law = sig2_law[0].subs(sg1[0], s1)
        Q30 = sp.expand(Qm.subs(s2, s2_law) - sp.diag(Q, Q))
        entry = sp.expand(Q30[0, 0])
        sol = sp.solve(sp.Eq(entry, 0), s1)
        bound = sp.simplify(sol[0]) if sol else None
        d["uncancelled"] = [sp.expand(sdot[i] - exp25[i]) for i in range(2)]  # what Eq. (25) does not have: 0 when it holds
        d["param_syms"] = {n: g.sym(n) for n in law.params.names}
        d.update({"ev25": ev25, "ev_forms": ev, "ev_s2": ev_s2, "ev_J": ev_J, "J": J, "Pm": Pm, "Qm": Qm, "resid29": resid29,
                  "Q30": Q30, "entry11": entry, "sigma1_bound": bound, "symbols": (s1, s2, P, Q), "detPm": sp.simplify(Pm.det()),
                  "ev_floor": [self._floor_evidence(g, i) for i in range(2)], "ev_learn": self._learning_evidence(g)})
        d["implicit"] = _fst_implicit(g, law) if law.options.get("discretisation") == "implicit" else None
        return d

    def lumped_split(self, values) -> str:
        """What the law cancels of the design model and what remains beside ``Xi (G - G_hat)`` (one sentence).

        The law's inverse system is meant to cancel every term of ``f(X, U, 0)``; a term left
        (e.g. the ``b(X) = A X`` compensation removed) is divided by ``Xi_i`` (it enters like ``G``)
        and bounded by interval arithmetic over the ranges the design model declares for its states or
        measured outputs at the
        parameter values, or named as a bound the user must supply when a symbol has no range.
        """
        d = self.derived
        plant = self.law.plant
        declared = {sg.name: sg.range for sg in (*plant.outputs, *plant.states) if getattr(sg, "range", None) is not None}
        ranges = {x: declared[x.name] for x in d["X"] if x.name in declared}
        at = {sym: values[n] for n, sym in d["param_syms"].items() if n in values}
        parts = []
        for i, rem in enumerate(d["uncancelled"]):
            if rem == 0:
                continue
            per = sp.simplify(rem / d["Xi"][i]).subs(at)
            sp_i = lumped_split(per, d["s"][i], {}, [], [], ranges)
            parts.append(f"channel {i + 1}: Eq. (25) does not hold, {sp_i['text']} (divided by Xi_{i + 1}: it enters ds/dt like "
                         f"G_{i + 1}, which Theorem 1's G = G_hat does not cover)")
        if not parts:
            return ("the law cancels every term of the design model f(X, U, 0) (Eq. 25): what remains is Xi (G - G_hat), the "
                    "MFNN's estimation error, with G = G_hat the theorem's setting (an assumption the user supplies)")
        return "; ".join(parts)

    def _floor_evidence(self, g: StepGraph, i: int) -> Evidence:
        """sigma1_i(k) >= sigma_min - mu1 Ts for every k: the rule keeps the set (sampled at random s, sigma1)."""
        law = self.law
        slot = f"sigma1_{i + 1}"
        sv = ca.SX.sym("s_free")
        nxt = rewrite(g.next(slot), [(g.tag("s")[i], sv)])
        sg = g.slots[slot].sym
        f = ca.Function("sig_next", [sg, sv, g.step.p_vec], [nxt])
        vals = law.resolve()
        P = law.pvec(vals)
        floor = vals[f"sigma_min_{i + 1}"] - vals[f"mu1_{i + 1}"] * law.Ts
        thr = vals[f"omega1_{i + 1}"]

        def pred(n):
            rng = np.random.default_rng(11 + i)
            K = floor + np.concatenate([np.zeros(n // 10), rng.exponential(0.05, n - n // 10)])
            S = thr * rng.uniform(-3.0, 3.0, n)
            out = np.array(f.map(n)(K[None, :], S[None, :], np.tile(P[:, None], (1, n)))).ravel()
            return out >= floor - 1e-12

        return sampled_property(f"sigma1 (channel {i + 1}) stays >= sigma_min - mu1 Ts (Sec. IV.B.1 rule)", pred)

    def _learning_evidence(self, g: StepGraph) -> Evidence:
        if "mfnn_w" not in g.slots:
            return Evidence("no MFNN (ablation)", True, "structural")
        r = g.tag_symbol("mfnn_r")
        Xi, s = g.tag_symbol("Xi"), g.tag_symbol("s")
        tw = g.sym("tau_w")
        want = [tw * rk * Xi[0] * s[0] for rk in r] + [tw * rk * Xi[1] * s[1] for rk in r]
        return prove_form(g, "dw_hat/dt = tau_w r zeta^T, zeta = Xi^T s (Theorem 2, Eq. 56)",
                          (g.next("mfnn_w") - g.slots["mfnn_w"].sym) / g.Ts, want, keep=["mfnn_r", "Xi", "s"])

    def rule_energy(self, values) -> float:
        """||r||^2 of the law's rule outputs at e = 0: the step iterated (learning off) to its fixed point."""
        law = self.law
        if not law.options.get("mfnn", True):
            return 0.0
        v = dict(values)
        for n in ["tau_w"] + [f"tau_v{i}" for i in range(1, 6)]:
            v[n] = 0.0
        P = law.pvec(v)
        z = law.initial_state(values)
        w = np.zeros(law.nw)
        f = law.step_function
        for _ in range(300):
            _, zn = f(z, w, P)
            z = np.array(zn, dtype=float).ravel()
        T = np.array(law.tag_function(z, w, P), dtype=float).ravel()
        i0 = 0
        for t in law.tags:
            n = t.expr.numel()
            if t.name == "mfnn_r":
                r = T[i0:i0 + n]
                return float(r @ r)
            i0 += n
        return 0.0

    def conditions(self, values, assumptions=None):
        law = self.law
        a = ASSUMPTIONS.resolve("FST-SMC assumptions", assumptions)
        d = self.derived
        s1, s2, Ps, Qs = d["symbols"]
        P, Q = values["P"], values["Q"]
        loop_ev = [combine("closed-loop sliding dynamics from the law graph", d["evidence"]), d["ev25"]]
        th1 = loop_ev + d["ev_forms"] + [d["ev_J"]]
        split = self.lumped_split(values)
        out = [decoupling_check(law, d["decoupling"], values), CheckResult(
            "closed_loop_surface", "ds/dt = " + "; ".join(sp.sstr(x) for x in d["sdot"]), "Eq. 25", d["ev25"].applies,
            detail=f"U of the law substituted into ds/dt with dX/dt = f(X, U, 0) + G of {law.plant.name}; " + split,
            origin="derived", origin_detail=f"law graph + design model {law.plant.name}", evidence=loop_ev,
            paper="ds/dt = -sigma1 Omega1 - sigma2 int Omega2 + Xi (G - G_hat) (Eq. 25)",
            paper_relation="equal" if d["ev25"].applies else "differs")]
        out.append(CheckResult("eq29", "Qm = -(J^T Pm + Pm J), J derived from the law, equals Eq. (29)", "Eqs. 27-29",
                               d["resid29"] == sp.zeros(2, 2) and d["ev_J"].applies,
                               detail=f"J = {sp.sstr(d['J'])}; residual {sp.sstr(d['resid29'].tolist())}; {split}",
                               latex=sp.latex(d["Qm"]),
                               origin="derived", origin_detail="J from the derived closed loop (G = G_hat); Pm the paper's (Eq. 27)",
                               assumed={"G_tilde": 0.0}, checked_along=TRAJECTORY, evidence=th1,
                               paper="Qm of Eq. (29)", paper_relation="equal" if d["resid29"] == sp.zeros(2, 2) else "differs"))
        out.append(CheckResult("eq30_diagonal", "with sigma2 of the law (= P + Q^2 + sigma1 Q), Qm - diag(Q,Q) is diagonal", "Eq. 30",
                               d["Q30"][0, 1] == 0 and d["Q30"][1, 0] == 0 and sp.simplify(d["Q30"][1, 1] - Qs) == 0,
                               detail=f"Qm - diag(Q,Q) = {sp.sstr(d['Q30'].tolist())}", origin="derived",
                               origin_detail="sigma2 read off the law", evidence=th1 + [d["ev_s2"]]))
        out.append(CheckResult("Pm_positive", "Pm = [[P+Q^2, -Q], [-Q, 1]] > 0 (det Pm = P > 0, trace > 0)", "Eq. 27",
                               P > 0 and (P + Q * Q + 1) > 0, value=0.0, bound=float(d["detPm"].subs({Ps: P, Qs: Q})),
                               origin="paper", origin_detail="the paper's Lyapunov matrix (Eq. 27)",
                               evidence=[pm_evidence(d)]))
        bnd = float(d["sigma1_bound"].subs({Ps: P, Qs: Q})) if d["sigma1_bound"] is not None else math.nan
        Ts = law.Ts
        for i in (1, 2):
            smin = values[f"sigma_min_{i}"]
            low = smin - values[f"mu1_{i}"] * Ts
            out.append(CheckResult(f"eq31_channel{i}", f"sigma1 >= sigma_min - mu1 Ts > (2P)^-1 (2PQ + 2Q^3 + Q), channel {i}",
                                   "Eq. 31", low > bnd, value=bnd, bound=low,
                                   detail=f"solved from Qm(1,1) - Q = {sp.sstr(d['entry11'])} > 0: sigma1 > {sp.sstr(d['sigma1_bound'])}",
                                   latex=r"\sigma_1 > \frac{2PQ+2Q^3+Q}{2P}", origin="derived",
                                   origin_detail="Eq. (31) solved from the derived Qm; the floor from the law's sigma1 rule",
                                   assumed={"G_tilde": 0.0}, checked_along=TRAJECTORY,
                                   evidence=th1 + [d["ev_s2"], d["ev_floor"][i - 1]],
                                   paper="sigma1 > (2P)^-1 (2PQ + 2Q^3 + Q) (Eq. 31)",
                                   paper_relation=threshold_relation(d["sigma1_bound"], (2 * Ps * Qs + 2 * Qs**3 + Qs) / (2 * Ps),
                                                                     {"P": P, "Q": Q}, side="lower")))
        Pm = np.array([[P + Q * Q, -Q], [-Q, 1.0]])
        ev = np.linalg.eigvalsh(Pm)
        ups = 0.5 * values["zeta1"] ** 2 * Q * math.sqrt(ev[0]) / ev[1]
        for i in (1, 2):
            s0 = a[f"s0_{i}"]
            m = np.array([values["zeta1"] * s0 ** 0.5 + values["zeta2"] * s0 ** values["alpha"], 0.0])
            V0 = float(m @ Pm @ m)
            T = 2.0 * math.sqrt(V0) / ups
            out.append(CheckResult(f"eq35_reaching_time_channel{i}", f"T <= 2 V1(s0)^0.5 / Upsilon, channel {i}", "Eqs. 32-35",
                                   True, value=T, detail=(f"Upsilon = 0.5 zeta1^2 Q lambda_min(Pm)^0.5/lambda_max(Pm) = {ups:.6g}, "
                                                          f"V1(s0) = {V0:.6g} for |s(0)| = {s0:g} (assumed); T <= {T:.6g} s"),
                                   latex=r"T = 2\Upsilon^{-1}V_1^{1/2}(s_0)", required=False, origin="paper",
                                   origin_detail="Eq. (35) with the Upsilon the bounds (32)-(33) support", assumed={f"s0_{i}": s0},
                                   evidence=th1))
        if law.options.get("mfnn", True) and "tau_w" in values:
            rates = [values["tau_w"]] + [values[f"tau_v{i}"] for i in range(1, 6)]
            out.append(CheckResult("thm2_rates", "tau_w > 0 and tau_i >= 0 (learning rates of Theorem 2)", "Eqs. 49-56",
                                   all(r >= 0 for r in rates) and rates[0] > 0, value=0.0, bound=min(rates), origin="paper",
                                   origin_detail="Theorem 2 as printed", evidence=[d["ev_learn"]]))
            out.append(CheckResult("thm2_sigma_xi", "sigma1 Xi > 0 (Xi >= I, sigma1 >= sigma_min > 0)", "Eqs. 57-58",
                                   min(values["sigma_min_1"], values["sigma_min_2"]) > 0, origin="paper",
                                   origin_detail="Theorem 2 as printed", evidence=d["ev_floor"] + loop_ev[:1]))
            for i in (1, 2):
                lam_i = values[f"mu1_{i}"] * math.sqrt(2.0 / a["varsigma"])
                out.append(CheckResult(f"eq55_channel{i}", f"dsigma1/dt = Lambda (varsigma/2)^0.5 gives Lambda = {lam_i:.4g} > 0",
                                       "Eqs. 51-55", lam_i > 0, value=0.0, bound=lam_i, required=False, origin="paper",
                                       origin_detail="Eq. (55) as printed", assumed={"varsigma": a["varsigma"]},
                                       evidence=[d["ev_floor"][i - 1]]))
            r2 = self.rule_energy(values)
            gval = Ts * math.sqrt(values["tau_w"] * r2)
            out.append(CheckResult("sampled_learning_loop", "Ts (tau_w ||r||^2)^0.5 < 1 (sampled MFNN learning loop; not from paper)",
                                   "Theorem 2 at Ts", gval < 1.0, value=gval, bound=1.0,
                                   detail=(f"||r||^2 = {r2:.6g}: the law's rule outputs at e = 0 (its step iterated 300 samples "
                                           f"with learning off), Ts = {Ts:g} s"), required=False, origin="derived",
                                   origin_detail="law graph (the learning law and the rule outputs r)", evidence=[d["ev_learn"]]))
        if d.get("implicit") is not None:
            out += implicit_fst_conditions(self, values, a)
        return out

    def sampled(self, values, assumptions=None):
        """The sampled generalised super-twisting map of each channel (docs/equations.md#sall-sampled-law).

        From the forms proved on the law's graph (Eq. 25 with Omega1 of Eq. 21, Omega2 = Omega1' Omega1
        of Eq. 22, sigma2 of Eq. 30): ``s_(k+1) = s_k + Ts (-sigma1 Omega1(s_k) + z_k)``,
        ``z_(k+1) = z_k - Ts sigma2 Omega2(s_k)`` with ``z = -sigma2 int Omega2``, sigma1 at the floor its
        rule keeps, Theorem 1's setting G = G_hat (no perturbation rate), from |s(0)| = s0_i.
        """
        a = ASSUMPTIONS.resolve("FST-SMC assumptions", assumptions)
        d = self.derived
        if not (d["ev25"].applies and all(e.applies for e in d["ev_forms"][:2]) and d["ev_s2"].applies):
            return []
        s, z = sp.Symbol("s_ch", real=True), sp.Symbol("z_ch", real=True)
        z1, z2, al = values["zeta1"], values["zeta2"], values["alpha"]
        om1 = z1 * sp.sign(s) * sp.sqrt(sp.Abs(s)) + z2 * sp.sign(s) * sp.Abs(s) ** al
        dom1 = z1 / (2 * sp.sqrt(sp.Abs(s))) + z2 * al * sp.Abs(s) ** (al - 1)
        out = []
        for i in (1, 2):
            sg1 = values[f"sigma_min_{i}"] - values[f"mu1_{i}"] * self.law.Ts
            sg2 = values["P"] + values["Q"] ** 2 + sg1 * values["Q"]
            out.append(sampled_twisting_law(f"s{i}", -sg1 * om1 + z, -sg2 * dom1 * om1, s, z, values, self.law.Ts,
                                            a[f"s0_{i}"], 0.0,
                                            "explicit Euler of the design model dX/dt = f(X, U, 0) + G with U held over Ts "
                                            f"(Eq. 25 derived on the law's graph), sigma1 at its floor {sg1:.6g}, sigma2 = "
                                            f"P + Q^2 + sigma1 Q = {sg2:.6g} (Eq. 30), G = G_hat (Theorem 1), from s = s0_{i}",
                                            steps=20000))
        return out

    def bounds(self, values, assumptions=None):
        law = self.law

        def gt(i):
            def m(run, lw, v):
                G = lumped_G(run, lw, v)
                Xi = tag_along(run, lw, v, "Xi")[:-1]
                Gh = np.column_stack([run["G1_hat"], run["G2_hat"]])[:-1]
                return Xi[:, i] * (G[:, i] - Gh[:, i])
            return m

        out = [Bound(f"Xi_{i + 1} (G_{i + 1} - G_hat_{i + 1})", 0.0, "rad/s" if i == 0 else "rad/s^2", gt(i),
                     used_by=f"eq29 / eq31 (Theorem 1: G = G_hat), channel {i + 1}") for i in range(2)] if law.plant.nd else []
        if out and self.derived.get("implicit") is not None:  # the implicit form's dead zone and band (g_max_i)
            a = ASSUMPTIONS.resolve("FST-SMC assumptions", assumptions)
            out += [Bound(f"Xi_{i + 1} (G_{i + 1} - G_hat_{i + 1}) (implicit dead zone)", a[f"g_max_{i + 1}"],
                          "rad/s" if i == 0 else "rad/s^2", gt(i),
                          used_by=f"implicit_dead_zone_holds_channel{i + 1}, residual_band_channel{i + 1} (g_max_{i + 1})")
                    for i in range(2)]
            out += [Bound(f"d/dt Xi_{i + 1} (G_{i + 1} - G_hat_{i + 1})", a[f"g_rate_{i + 1}"], "rad/s^2" if i == 0 else "rad/s^3",
                          (lambda m: lambda run, lw, v: np.diff(m(run, lw, v)) / lw.Ts)(gt(i)),
                          used_by=f"implicit_dead_zone_holds_channel{i + 1} (g_rate_{i + 1})") for i in range(2)]
        return out


# --- TSMC / DTSMC ------------------------------------------------------------------------------------------------

class TSMCAnalysis(Analysis):
    """TSMC (diagonal inverse) and DTSMC (exact inverse): ds/dt derived, reaching outside |s| <= phi_b."""

    def derive(self, g: StepGraph) -> dict:
        law = self.law
        d = closed_loop(g, law, keep=["Xi", "s"])
        d.pop("cm")
        sdot, G, Xi, s = d["sdot"], d["G"], d["Xi"], d["s"]
        params = [g.sym(n) for n in law.params.names]
        out = []
        for i in range(2):
            terms = sp.Add.make_args(sp.expand(sdot[i]))
            own = [t for t in terms if t.free_symbols <= set(params) | {s[i]}]
            lumped = sp.Add(*[t for t in terms if t not in own])
            reach_part = sp.Add(*own)
            ell = sp.Symbol(f"l_{i + 1}", real=True)
            dmax = sp.Symbol(f"d_max_{i + 1}", nonnegative=True)
            red = reaching(reach_part + ell, s[i], [Bounded(ell, dmax)], g.sym("phi_b"), allowed=params + [dmax],
                           what=f"s{i + 1} ds{i + 1}/dt <= -eta |s{i + 1}| for |s{i + 1}| > phi_b")
            coupling = sp.expand(lumped - Xi[i] * G[i])
            thr = sp.solve(sp.Eq(red.eta, 0), dmax) if red.eta is not None else []  # the d_max threshold, once per graph
            out.append({"reach": reach_part, "lumped": lumped, "coupling": coupling, "red": red, "dmax": dmax,
                        "thr": thr[0] if thr else None})
        d["channels"] = out
        return d

    def conditions(self, values, assumptions=None):
        law = self.law
        a = BASE_ASSUMPTIONS.resolve(f"{law.title} assumptions", assumptions)
        d = self.derived
        loop_ev = [combine("closed-loop sliding dynamics from the law graph", d["evidence"])]
        res = [decoupling_check(law, d["decoupling"], values), CheckResult(
            "closed_loop_surface", "ds/dt = " + "; ".join(sp.sstr(x) for x in d["sdot"]), "docs/equations.md#s002-baselines",
            bool(loop_ev[0].applies), detail="U of the law substituted into ds/dt with dX/dt = f(X, U, 0) + G; lumped terms: "
            + "; ".join(f"channel {i + 1}: {sp.sstr(c['lumped'])}" for i, c in enumerate(d["channels"])),
            origin="derived", origin_detail=f"law graph + design model {law.plant.name}", evidence=loop_ev,
            paper="ds/dt = -K1 s - K2 tanh(s/phi_b) + Xi G (the baselines' definition, docs/equations.md#s002-baselines)",
            paper_relation=("equal" if all(c["coupling"] == 0 for c in d["channels"])
                            else "plus the input coupling the diagonal inverse leaves: "
                            + "; ".join(sp.sstr(c["coupling"]) for c in d["channels"] if c["coupling"] != 0)))]
        for i, c in enumerate(d["channels"]):
            red = c["red"]
            ev = loop_ev + [red.evidence]
            if red.eta is None:
                res.append(CheckResult(f"reaching_channel{i + 1}", "does not apply", "Lyapunov", False, detail=red.evidence.differs,
                                       origin="derived", evidence=ev))
                continue
            thr = c["thr"]
            vals = {**values, **a}
            bound = numeric(thr, vals) if thr is not None else None
            dm = a[f"d_max_{i + 1}"]
            rest = c["coupling"]
            rests = (f"; the law leaves {sp.sstr(rest)} uncancelled (a state-dependent term of the design model): the condition "
                     f"rests on the assumption that d_max_{i + 1} bounds Xi_{i + 1} G_{i + 1} plus that term over the operating "
                     "range, which the user must supply (no bound is derived here)") if rest != 0 else \
                f"; the law cancels every term of the design model: l_{i + 1} = Xi_{i + 1} G_{i + 1}, the disturbance alone"
            res.append(CheckResult(
                f"reaching_channel{i + 1}", f"d_max_{i + 1} < {_pretty(thr) if thr is not None else '?'}  (s ds/dt <= -eta |s| for |s| > phi_b)",
                "Lyapunov, V = s^2/2", bound is not None and dm < bound, value=dm, bound=bound,
                detail=f"derived: ds{i + 1}/dt = {sp.sstr(c['reach'])} + l_{i + 1}, l_{i + 1} = {sp.sstr(c['lumped'])}, |l| <= d_max{rests}",
                origin="derived" if rest == 0 else "assumption",
                origin_detail=("worst case of the derived s ds/dt over the lumped term, outside the boundary layer"
                               + ("" if rest == 0 else f"; assumption: |Xi G + {sp.sstr(rest)}| <= d_max_{i + 1}")),
                assumed={f"d_max_{i + 1}": dm}, checked_along=TRAJECTORY, evidence=ev))
        return res

    def sampled(self, values, assumptions=None):
        """The sampled law of s1, s2 (docs/equations.md#sall-sampled-law): Euler of the design model, U held over Ts."""
        a = BASE_ASSUMPTIONS.resolve(f"{self.law.title} assumptions", assumptions)
        d = self.derived
        out = []
        for i, c in enumerate(d["channels"]):
            ell = sp.Symbol(f"l_{i + 1}", real=True)
            out.append(sampled_sign_law(f"s{i + 1}", c["reach"] + ell, d["s"][i], [Bounded(ell, c["dmax"])], {**values, **a},
                                        self.law.Ts, 1.0,
                                        f"explicit Euler of the design model dX/dt = f(X, U, 0) + G with U held over Ts (the "
                                        f"derived ds{i + 1}/dt), |l_{i + 1}| <= d_max_{i + 1} = {a[f'd_max_{i + 1}']:g}, "
                                        f"|s{i + 1}| up to 1", band_limit=values["phi_b"]))
        return out

    def reaching(self, values, assumptions=None):
        a = BASE_ASSUMPTIONS.resolve(f"{self.law.title} assumptions", assumptions)
        etas = []
        for c in self.derived["channels"]:
            etas.append(numeric(c["red"].eta, {**values, **a}) if c["red"].eta is not None else math.nan)
        return Reaching(["s1", "s2"], etas, [values["phi_b"]] * 2, "s ds/dt <= -eta |s|")

    def bounds(self, values, assumptions=None):
        a = BASE_ASSUMPTIONS.resolve(f"{self.law.title} assumptions", assumptions)
        K1, K2, phi = [values["K1_1"], values["K1_2"]], [values["K2_1"], values["K2_2"]], values["phi_b"]
        Ts = self.law.Ts

        def lumped(i):
            def m(run, lw, v):
                sv = run[f"s{i + 1}"]
                return np.diff(sv) / Ts + K1[i] * sv[:-1] + K2[i] * np.tanh(sv[:-1] / phi)
            return m

        return [Bound(f"l_{i + 1} = ds{i + 1}/dt + K1 s + K2 tanh(s/phi_b)", a[f"d_max_{i + 1}"], "rad/s" if i == 0 else "rad/s^2",
                      lumped(i), used_by=f"reaching_channel{i + 1} (d_max_{i + 1})") for i in range(2)]


# --- FST-SMC with the implicit super-twisting core (docs/implicit.md) -----------------------------------------------
#
# Per channel the derived ds/dt is sw + Xi (G - G_hat) (Eq. 25) with sw = -sigma1 Omega1 - sigma2 int Omega2 read off
# the graph.  With the one-step model s_(k+1) = s_k + Ts sw (G = G_hat) and I_k = I_(k-1) + Ts Omega2, the backward-Euler
# step of Eqs. (20)-(22) with the square-root term and the sign at k+1, the fractional powers and the gains at k, is
#
#     s+ + Ts sigma1 zeta1 sig(s+)^(1/2) + Ts^2 sigma2 (zeta1^2/2) Sgn(s+)  contains
#     z = s_k + Ts (-sigma2 I_(k-1) - sigma1 zeta2 sig(s_k)^alpha - Ts sigma2 rest(s_k)),
#     rest = (0.5 + alpha) zeta1 zeta2 sig(s)^(alpha - 0.5) + alpha zeta2^2 sig(s)^(2 alpha - 1)
#
# checked at sampled states against a bisection of the inclusion (independent of the graph).  In the dead zone
# |z| <= d = Ts^2 sigma2 zeta1^2/2 the model's s_(k+1) is 0 (deadbeat): the plant leaves s_(k+1) = Ts g_k,
# g = Xi (G - G_hat), -sigma2 I_k = -s_k/Ts - f_k (f = -sigma1 zeta2 sig(s)^alpha), and the next
# z = Ts (g_k - g_(k-1)) + Ts (f_(k+1) - f_k) - Ts^2 sigma2 rest(s_(k+1)) (+ the change of sigma2 over one sample),
# |f_(k+1) - f_k| <= sigma1 zeta2 2^(1-alpha) (Ts^2 g_rate)^alpha + mu1 Ts zeta2 (Ts g_max)^alpha (Hoelder, 0 < alpha <= 1;
# sigma1 at its floor: |s| <= Ts g_max < omega1 there): the dead zone holds while
# g_rate + sigma1 zeta2 2^(1-alpha) (Ts^2 g_rate)^alpha / Ts + mu1 zeta2 (Ts g_max)^alpha + sigma2 rest(Ts g_max)
# + Q mu1 g_max / sigma2 < sigma2 zeta1^2 / 2.

IMPLICIT_POINTS = 1000


def _fst_implicit(g: StepGraph, law) -> list[dict]:
    """Per channel: the graph's switching term sw and the integral I_k as functions of (s_k, I_(k-1), sigma1)."""
    out = []
    s = g.tag_symbol("s")
    sg1 = g.tag_symbol("sigma1")
    keep = ["s", "sigma1"]
    om1, I2, sig2 = g.sympy("Omega1", keep=keep), g.sympy("I_Omega2", keep=keep), g.sympy("sigma2", keep=["sigma1"])
    for i in range(2):
        I_prev = g.slot_symbols[f"int_Omega2_{i + 1}"]
        I_prev = I_prev[0] if isinstance(I_prev, list) else I_prev
        sw = sp.expand(-sg1[i] * om1[i] - sig2[i] * I2[i])
        args = (s[i], I_prev, sg1[i])
        params = {g.sym(n) for n in law.params.names}
        stray = sorted(x.name for x in (sw.free_symbols | I2[i].free_symbols) - set(args) - params)
        out.append({"sw": sw, "I": I2[i], "sigma2": sig2[i], "args": args, "stray": stray})
    return out


def _inclusion(c: float, d: float, z: float) -> float:
    """The s with ``z in s + c sig(s)^(1/2) + d Sgn(s)`` (c, d > 0), by bisection of that monotone map."""
    if -d <= z <= d:
        return 0.0
    lo, hi = (0.0, abs(z)) if z > 0 else (-abs(z), 0.0)
    for _ in range(400):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if mid + c * math.copysign(math.sqrt(abs(mid)), mid) + d * math.copysign(1.0, mid) < z:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _sg(x: float, a: float) -> float:
    return math.copysign(abs(x) ** a, x) if x != 0.0 else 0.0


def _fst_functions(ch: dict, values: dict):
    """sw, I_k (of s_k, I_(k-1), sigma1) and sigma2 (of sigma1) at the parameter values, as float functions."""
    free = ch["sw"].free_symbols | ch["I"].free_symbols | ch["sigma2"].free_symbols
    at = tuple(sorted(((x, values[x.name]) for x in free if x.name in values), key=lambda xv: xv[0].name))
    return _fst_lambdified(ch["sw"], ch["I"], ch["sigma2"], tuple(ch["args"]), at)


@functools.lru_cache(maxsize=8)
def _fst_lambdified(sw, I_k, sigma2, args, at):
    # the one-step check and the iterated run of a channel read the same functions: substituted and compiled once
    sub = dict(at)
    return (sp.lambdify(args, sw.subs(sub), "math"), sp.lambdify(args, I_k.subs(sub), "math"),
            sp.lambdify([args[2]], sigma2.subs(sub), "math"))


def implicit_fst_one_step(an, values: dict, i: int, points: int = IMPLICIT_POINTS, seed: int = 4) -> tuple[list, dict]:
    """Evidence that channel ``i``'s switching term is the backward-Euler step (module comment above), and its dead zone."""
    ch = an.derived["implicit"][i]
    if ch["stray"]:
        ev = Evidence(f"sw_{i + 1} is a function of (s, I, sigma1)", False, "symbolic", differs=f"free symbols {', '.join(ch['stray'])}")
        return [ev, ev], {"zone": math.nan, "inside": 0, "outside": 0}
    f_sw, f_I, f_s2 = _fst_functions(ch, values)
    h = an.law.Ts
    z1, z2, al = float(values["zeta1"]), float(values["zeta2"]), float(values["alpha"])
    floor = values[f"sigma_min_{i + 1}"] - values[f"mu1_{i + 1}"] * h
    rng = np.random.default_rng(seed + i)
    worst, worst_out, zone, n_in, n_out = 0.0, 0.0, 0.0, 0, 0
    for j in range(points):
        sg1 = floor * (1.0 + rng.exponential(0.5))
        sg2 = float(f_s2(sg1))
        if j % 3 == 0:
            s, Ip = rng.normal() * 10.0 ** rng.uniform(-12, -7), rng.normal() * 10.0 ** rng.uniform(-8, -3)
        else:
            s, Ip = rng.normal() * 10.0 ** rng.uniform(-8, 0), rng.normal() * 10.0 ** rng.uniform(-4, 1)
        sw, Ik = float(f_sw(s, Ip, sg1)), float(f_I(s, Ip, sg1))
        rest = (0.5 + al) * z1 * z2 * _sg(s, al - 0.5) + al * z2 * z2 * _sg(s, 2.0 * al - 1.0)
        fk = -sg1 * z2 * _sg(s, al)
        c, dz = h * sg1 * z1, h * h * sg2 * 0.5 * z1 * z1
        z = s + h * (-sg2 * Ip + fk - h * sg2 * rest)
        ref = _inclusion(c, dz, z)
        s1 = s + h * sw
        scale = max(abs(s), h * sg2 * abs(Ip), h * abs(fk), h * h * sg2 * abs(rest), dz)
        v = ((Ik - Ip) / h - rest) / (0.5 * z1 * z1)
        vs = 1.0 + abs(rest) / (0.5 * z1 * z1) + abs(Ip) / h  # rounding of (I_k - I_(k-1)) / Ts
        bad_v = abs(v - min(max(z / dz, -1.0), 1.0)) > 1e-9 * vs
        worst = max(worst, abs(s1 - ref) / scale, 1.0 if bad_v else 0.0)
        if abs(s1) <= 1e-12 * scale:
            zone = max(zone, abs(z) / dz)
        if abs(z) <= dz:
            n_in += 1
        else:
            n_out += 1
            rhs = -sg1 * (z1 * _sg(ref, 0.5) + z2 * _sg(s, al)) - sg2 * (Ip + h * (0.5 * z1 * z1 * math.copysign(1.0, z) + rest))
            mag = sg1 * (z1 * abs(ref) ** 0.5 + z2 * abs(s) ** al) + sg2 * (abs(Ip) + h * (z1 * z1 + abs(rest))) + abs(s) / h
            worst_out = max(worst_out, abs(sw - rhs) / mag)
    tol = 1e-11
    ok = worst <= tol and n_in > 0 and n_out > 0
    ev = Evidence(f"channel {i + 1}: s_k + Ts sw solves s+ + Ts sigma1 zeta1 sig(s+)^(1/2) + Ts^2 sigma2 (zeta1^2/2) Sgn(s+) contains "
                  "z (the backward-Euler step of Eqs. 20-22), I_k = I_(k-1) + Ts ((zeta1^2/2) clip(z/d) + rest)", ok, "sampled",
                  points=points, max_deviation=worst,
                  differs="" if ok else f"largest residual {worst:.3g} against the bisection of the inclusion")
    ev_out = Evidence(f"channel {i + 1}: outside the dead zone sw is Eqs. (20)-(22) with sig(s)^(1/2) and sign(s) at k+1",
                      worst_out <= tol and n_out > 0, "sampled", points=n_out, max_deviation=worst_out,
                      differs="" if worst_out <= tol else f"largest deviation {worst_out:.3g} from Eqs. (20)-(22) at k+1")
    return [ev, ev_out], {"zone": zone, "inside": n_in, "outside": n_out}


def implicit_fst_run(an, values: dict, a: dict, i: int, steps: int = 20000) -> dict:
    """Channel ``i``'s derived step iterated with ds/dt = sw + g, |g| <= g_max, |dg/dt| = g_rate (a triangle wave from
    g = g_max), sigma1 at its floor, from s = s0_i with -sigma2 I + g = 0: samples to the band Ts g_max."""
    f_sw, f_I, f_s2 = _fst_functions(an.derived["implicit"][i], values)
    h = an.law.Ts
    sg1 = values[f"sigma_min_{i + 1}"] - values[f"mu1_{i + 1}"] * h
    gm, rate = a[f"g_max_{i + 1}"], a[f"g_rate_{i + 1}"]
    band = h * gm
    s, gk, slope = a[f"s0_{i + 1}"], gm, -rate
    Ip = gk / float(f_s2(sg1))
    last_out, tail = -1, 0.0
    for k in range(steps):
        sw, Ik = f_sw(s, Ip, sg1), f_I(s, Ip, sg1)
        s, Ip = s + h * (sw + gk), Ik
        if not math.isfinite(s):
            return {"steps": math.inf, "band": math.inf, "bound": band, "sigma1": sg1}
        if abs(s) > band * (1.0 + 1e-9):
            last_out = k
        if k >= steps // 2:
            tail = max(tail, abs(s))
        gk += h * slope
        if abs(gk) >= gm:
            gk, slope = math.copysign(gm, gk), -slope
    return {"steps": last_out + 2 if last_out < steps - 1 else math.inf, "band": tail, "bound": band, "sigma1": sg1}


def fst_dead_zone_push(values: dict, a: dict, i: int, Ts: float) -> tuple[float, bool]:
    """``|z| / Ts^2`` bound of channel ``i`` in the dead zone (module comment above) and whether ``Ts g_max < omega1``
    with ``0.5 <= alpha <= 1`` (sigma1 at its floor there, the Hoelder bound valid)."""
    z1, z2, al, Q = values["zeta1"], values["zeta2"], values["alpha"], values["Q"]
    mu1 = values[f"mu1_{i + 1}"]
    sg1 = values[f"sigma_min_{i + 1}"] - mu1 * Ts
    sg2 = values["P"] + Q * Q + sg1 * Q
    gm, rate = a[f"g_max_{i + 1}"], a[f"g_rate_{i + 1}"]
    y = Ts * gm
    rest = (0.5 + al) * z1 * z2 * y ** (al - 0.5) + al * z2 * z2 * y ** (2 * al - 1)
    push = rate + sg1 * z2 * 2.0 ** (1.0 - al) * (Ts * Ts * rate) ** al / Ts + mu1 * z2 * y ** al + sg2 * rest + Q * mu1 * gm / sg2
    return push, bool(y < values[f"omega1_{i + 1}"] and 0.5 <= al <= 1.0)


def implicit_fst_conditions(an, values: dict, a: dict) -> list[CheckResult]:
    """The derived conditions of FST-SMC with the implicit super-twisting core (module comment above), per channel."""
    d = an.derived
    h = an.law.Ts
    loop_ev = [combine("closed-loop sliding dynamics from the law graph", d["evidence"]), d["ev25"]]
    z1, Q = values["zeta1"], values["Q"]
    out = []
    for i in range(2):
        evs, facts = implicit_fst_one_step(an, values, i)
        base = loop_ev + evs
        ok = all(e.applies for e in base)
        sg1 = values[f"sigma_min_{i + 1}"] - values[f"mu1_{i + 1}"] * h
        sg2 = values["P"] + Q * Q + sg1 * Q
        dz = h * h * sg2 * 0.5 * z1 * z1
        out.append(CheckResult(
            f"one_step_reaching_channel{i + 1}", f"s{i + 1}_(k+1) = 0 of the one-step model wherever |z| <= Ts^2 sigma2 zeta1^2/2 "
            "(dead zone read off the step)", "docs/equations.md#sall-implicit", ok and facts["zone"] <= 1.0 + 1e-9,
            value=facts["zone"], bound=1.0, relation="<=",
            detail=(f"largest |z| / (Ts^2 sigma2 zeta1^2/2) the step maps to s_(k+1) = 0 at the sampled points: {facts['zone']:.6g} "
                    f"({facts['inside']} in the dead zone, {facts['outside']} outside); {dz:.6g} at the sigma1 floor {sg1:.6g}"),
            required=False, origin="derived", origin_detail="the derived switching term of the law's graph at sampled states",
            evidence=base))
        gm, rate = a[f"g_max_{i + 1}"], a[f"g_rate_{i + 1}"]
        y = h * gm
        push, below = fst_dead_zone_push(values, a, i, h)
        out.append(CheckResult(
            f"implicit_dead_zone_holds_channel{i + 1}", "g_rate + sigma1 zeta2 2^(1-alpha) (Ts^2 g_rate)^alpha / Ts + mu1 zeta2 "
            f"(Ts g_max)^alpha + sigma2 rest(Ts g_max) + Q mu1 g_max / sigma2 < sigma2 zeta1^2 / 2 and Ts g_max < omega1, "
            f"channel {i + 1} (the sampled loop stays in the dead zone)",
            "docs/implicit.md", ok and below and push < sg2 * 0.5 * z1 * z1, value=push, bound=sg2 * 0.5 * z1 * z1,
            detail=(f"in the dead zone s_(k+1) = Ts g_k and the next |z| <= Ts^2 ({push:.6g}) with sigma1 at its floor {sg1:.6g}, "
                    f"sigma2 = {sg2:.6g} (Eq. 30); g_max = {gm:g}, g_rate = {rate:g} (assumed); Ts g_max = {y:.6g} "
                    f"{'<' if y < values[f'omega1_{i + 1}'] else '>='} omega1 = {values[f'omega1_{i + 1}']:g}"),
            origin="derived", origin_detail="the one-step form proved on the derived switching term; assumptions g_max, g_rate",
            assumed={f"g_max_{i + 1}": gm, f"g_rate_{i + 1}": rate}, checked_along=TRAJECTORY,
            evidence=base + [d["ev_s2"], d["ev_floor"][i]]))
        run = implicit_fst_run(an, values, a, i)
        reached = math.isfinite(run["steps"]) and run["band"] <= run["bound"] * (1 + 1e-9)
        out.append(CheckResult(
            f"residual_band_channel{i + 1}", f"|s{i + 1}| <= Ts g_max once in the dead zone (G = G_hat in the one-step model)",
            "docs/equations.md#sall-implicit", ok and reached, value=run["band"], bound=run["bound"], relation="<=",
            detail=(f"Ts = {h:g} s: band Ts g_max = {run['bound']:.6g}; the derived step iterated 20000 samples from s = s0 with "
                    f"|g| <= g_max, |dg/dt| = g_rate: largest |s| over the last half {run['band']:.6g}"),
            required=False, origin="derived", origin_detail="the one-step form proved on the step; the derived step iterated",
            assumed={f"g_max_{i + 1}": gm, f"g_rate_{i + 1}": rate}, evidence=base))
        out.append(CheckResult(
            f"finite_step_reaching_channel{i + 1}", f"k_r samples from s = s0_{i + 1} to the band |s| <= Ts g_max (the derived step "
            "iterated)", "docs/implicit.md", ok and reached, value=float(run["steps"]),
            detail=(f"informational: sigma1 at its floor {run['sigma1']:.6g}, g a triangle wave of slope g_rate from g = g_max, "
                    f"-sigma2 I + g = 0 at the start: |s| <= Ts g_max from sample {run['steps']} on"),
            required=False, origin="derived", origin_detail="the derived switching term of the law's graph, iterated",
            assumed={f"s0_{i + 1}": a[f"s0_{i + 1}"], f"g_max_{i + 1}": gm, f"g_rate_{i + 1}": rate}, evidence=base))
    return out
