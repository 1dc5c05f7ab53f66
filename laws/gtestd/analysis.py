"""Stability analysis of the seed-000 laws, derived from each law's step graph and the GTESTD model.

Every law of this paper is a time-delay-estimation law on the ultra-local model
``dT1/dt = G + chi alpha`` (Eq. 16; ``G`` lumps everything else, ``G_tilde = G - G_hat`` is the TDE
error).  :mod:`smcgen.core.analysis` reads the law's own CasADi step -- the tagged sliding variable
``s``, the bracket ``B``, the fractional derivative, the running integral and the held ``e(0)`` of
the surface, the TDE estimate, the adaptive gain and its update -- and forms the continuous-time
closed loop in SymPy:

* ``ds/dt`` by the chain rule, ``dT1*/dt`` as the reference rate input, ``dT1/dt = G + chi alpha``
  with ``alpha`` the law's own control expression (before actuator limits);
* for the proposed law, ``dV/dt`` of Eq. (50) with ``dW_hat/dt`` read off the weights' update;
* the reaching condition from the worst case over ``|G_tilde| <= G_tilde_max`` (baselines) or
  ``|G_tilde| <= W*^T H + sigma_a`` (proposed, Eq. 44), which gives the threshold
  ``sigma_a,max < kappa/eta`` -- computed, not typed.

The plant enters through its own graph: the relative degree of T1 in alpha (1, the order of the
TDE), the input gain ``dT1dot/dalpha`` (the TDE ratio condition, the PID derivative loop) from
:func:`smcgen.core.decoupling.analyse_decoupling`.  The GL operator is proved to be
Grunwald-Letnikov with independently computed weights, the TDE estimate to be Eq. (18).

Quantities the paper leaves open (sigma_a,max, ||W*||, theta0, s(0), |G_tilde|max, the smallest
filament resistance R_min) are assumptions with stated defaults that ``smcgen inspect --set``
overrides; the case study measures them along the simulated loops (``[gtestd_trajectory]``).
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import sympy as sp

from smcgen.core.analysis import (STEADY_K, Analysis, Bound, Bounded, ContinuousModel, Reaching, StepGraph, cancel_by_value,
                                  combine, implicit_layer, lumped_split, numeric, prove_form, reaching, remainder_assumption,
                                  routh_hurwitz, sampled_sign_law, threshold_relation)
from smcgen.core.decoupling import analyse_decoupling, declared_box
from smcgen.core.interval import prove_sign
from smcgen.core.law import CheckResult, Evidence
from smcgen.core.params import Param, ParameterError, ParamSet, in_range, nonnegative, positive
from smcgen.laws.blocks.gl import gl_evidence
from smcgen.laws.blocks.tde import tde_terms
from smcgen.models.gtestd import GTESTD

__all__ = ["plant_facts", "relative_degree_check", "true_gain", "max_slope", "ratio_box", "tde_ratio_range", "tde_ratio_condition", "tde_model",
           "closed_loop", "surface_evidence", "tde_error", "ProposedAnalysis", "GTSMCAnalysis", "GFOFTSMCAnalysis",
           "MFIPIDCAnalysis", "PIDAnalysis"]

NFP = "not from paper"
R_MIN = Param("R_min", 3.08, unit="Ohm", doc="smallest filament resistance the loop meets (nominal)", symbol="R", eq="Eq. 3", conditions=(positive(),), source=NFP)
R_MAX = Param("R_max", 6.5, unit="Ohm", doc="largest filament resistance the loop meets (Case III peaks at 6.45 Ohm; used where the plant declares no range of R)",
              symbol="R", eq="Eq. 3", conditions=(positive(),), source=NFP)
PLANT_ASSUMPTIONS = ParamSet([R_MIN, R_MAX])
BOUND_ASSUMPTIONS = ParamSet(
    [Param("G_tilde_max", 100.0, unit="K/s", doc="bound on the TDE error |G_tilde| (Assumption 5, assumed)", symbol="g0", eq="Eq. 38", conditions=(nonnegative(),), source=NFP), R_MIN, R_MAX]
)
ASSUMPTIONS = ParamSet(
    [
        Param("sigma_a_max", 100.0, unit="K/s", doc="bound on the RBF approximation error sigma_a (assumed)", symbol="sigma_a,max", eq="Eq. 44, 55", conditions=(nonnegative(),), source=NFP),
        Param("W_star_norm", 100.0, unit="-", doc="norm of the ideal RBF weights ||W*|| (assumed)", symbol="||W*||", eq="Eq. 56-59", conditions=(nonnegative(),), source=NFP),
        Param("theta0", 0.5, unit="-", doc="Lemma 2 constant", symbol="theta0", eq="Eq. 12, 59", conditions=(in_range(0.0, 1.0),), source=NFP),
        Param("s0", 0.0, unit="K", doc="initial sliding variable (0 by construction of Eq. 30)", symbol="s(0)", eq="Eq. 30, 62", conditions=(), source=NFP),
        R_MIN,
        R_MAX,
    ]
)
TRAJECTORY = "smcgen run: table gtestd_trajectory"
KAPPA, ETA = sp.Symbol("kappa", positive=True), sp.Symbol("eta", positive=True)


def _pretty(e) -> str:
    return sp.sstr(e).replace("/", " / ")


# --- the plant --------------------------------------------------------------------------------------

def plant_facts(plant=None) -> dict:
    """From the plant's own graph: relative degree of T1 in alpha, dT1/dt and dT1dot/dalpha in SymPy."""
    plant = plant or GTESTD()
    res = analyse_decoupling(plant)
    (al,) = res.symbols["u"]
    f = res.lie[0] if res.lie else None
    slope = sp.simplify(res.decoupling_matrix[0, 0]) if res.decoupling_matrix is not None else None
    return {"order": res.relative_degrees[0], "alpha": al, "f": f, "slope": slope, "plant": plant.name,
            "theta": list(res.symbols["theta"]), "d": list(res.symbols["d"]), "x": list(res.symbols["x"])}


def _plant_subs(facts: dict, plant, R: float) -> dict:
    sub = {s: plant.params.defaults()[s.name] for s in facts["theta"]}
    sub.update({s: R for s in facts["d"]})
    sub.update({s: v for s, v in zip(facts["x"], plant.x0)})
    return sub


def relative_degree_check(law, facts: dict, order: int = 1) -> CheckResult:
    """The condition that T1 has relative degree ``order`` in alpha (the ultra-local model, Eq. 16)."""
    r = facts["order"]
    ev = Evidence(f"T1 has relative degree {order} in alpha (the TDE estimates dT1/dt)", r == order, "symbolic",
                  differs="" if r == order else f"the plant's relative degree is {r}",
                  detail=f"dT1/dt = {sp.sstr(facts['f'])}")
    return CheckResult("relative_degree", f"relative degree of T1 in alpha = {order} (ultra-local model, Eq. 16)", "Eq. 3, 16",
                       r == order, value=float(r) if r is not None else None, bound=float(order),
                       detail=f"derived from the plant {facts['plant']}: dT1/dt = {sp.sstr(facts['f'])}",
                       origin="derived", origin_detail=f"plant model {facts['plant']} (Lie derivatives)", evidence=[ev])


def true_gain(facts: dict, plant, R: float) -> float:
    """Mean slope of dT1/dt over the firing-angle range (0, pi): (f(pi) - f(0)) / pi at R, from the plant's graph."""
    al = facts["alpha"]
    sub = _plant_subs(facts, plant, R)
    f = facts["f"].subs(sub)
    return float(((f.subs(al, sp.pi) - f.subs(al, 0)) / sp.pi).evalf(30))


def max_slope(facts: dict, plant, R: float) -> tuple[float, str]:
    """max over alpha in [0, pi] of |dT1dot/dalpha| (stationary points of the derived slope and the ends)."""
    al = facts["alpha"]
    slope = facts["slope"].subs(_plant_subs(facts, plant, R))
    cands = [sp.Integer(0), sp.pi]
    try:
        cands += [c for c in sp.solve(sp.diff(slope, al), al) if c.is_real and 0 <= float(c) <= math.pi]
        how = "stationary points of the derived slope"
    except NotImplementedError:  # pragma: no cover - the slope of Eq. (3) is solvable
        grid = np.linspace(0.0, math.pi, 20001)
        cands += [sp.Float(float(g)) for g in grid]
        how = "20001-point grid"
    vals = [abs(float(slope.subs(al, c).evalf(30))) for c in cands]
    return max(vals), how


def ratio_box(plant, R_min: float, R_max: float) -> list[tuple[str, float, float, str]]:
    """The box the TDE ratio is bounded over: ``(name, lo, hi, where from)`` of every state, disturbance
    and parameter of ``plant`` (docs/equations.md#sall-analysis-round-two).

    A state over its declared ``range``, else over the declared range of an output that is that
    state (``h`` the state itself), else at x0; a disturbance over its declared range, else over the
    assumed ``[R_min, R_max]``; the parameters at their defaults.
    """
    declared = declared_box(plant)
    out = []
    for sg, x0 in zip(plant.states, plant.x0):
        (a, b), src = declared.get(sg.name, ((float(x0), float(x0)), "x0 (no range declared)"))
        out.append((sg.name, a, b, src))
    for sg in plant.disturbances:
        (a, b), src = declared.get(sg.name, ((float(R_min), float(R_max)), "assumed [R_min, R_max] (no range declared)"))
        out.append((sg.name, a, b, src))
    defaults = plant.params.defaults()
    out += [(nm, float(defaults[nm]), float(defaults[nm]), "default") for nm in plant.params.names]
    return out


def tde_ratio_range(chi: float, plant, R_min: float, R_max: float, facts: dict | None = None, samples: int = 1000) -> dict:
    """chi_true / chi over :func:`ratio_box`, chi_true = (T1dot(alpha = pi) - T1dot(alpha = 0)) / pi from the plant's graph.

    ``0 < ratio`` and ``ratio < 2`` are each proved on the box by interval arithmetic with bisection
    (:func:`smcgen.core.interval.prove_sign`); ``samples`` random points and the box's corners give
    the worst point (the smallest margin ``min(ratio, 2 - ratio)``).  Returns ``proved``, ``local``
    (the box is one point), ``worst`` ``{name: value}``, ``worst_ratio``, ``lo``/``hi`` (sampled
    extremes), ``box`` (the ranged entries) and ``boxes`` (sub-boxes evaluated).
    """
    order = (facts or {}).get("order") or 1
    x, u = ca.SX.sym("x", plant.nx), ca.SX.sym("u", plant.nu)
    dd, th = ca.SX.sym("d", plant.nd), ca.SX.sym("th", len(plant.params))
    phi = plant.h(x, th)[0]
    for _ in range(int(order)):
        phi = ca.mtimes(ca.jacobian(phi, x), plant.f(x, u, dd, th))
    at = [ca.DM([a] + [0.0] * (plant.nu - 1)) for a in (math.pi, 0.0)]
    mean = (ca.substitute(phi, u, at[0]) - ca.substitute(phi, u, at[1])) / math.pi
    v = ca.vertcat(x, dd, th)
    r = ca.Function("ratio", [v], [mean / chi])
    m2 = ca.Function("margin2", [v], [2.0 - mean / chi])
    box = ratio_box(plant, R_min, R_max)
    lo = np.array([b[1] for b in box])
    hi = np.array([b[2] for b in box])
    p_lo, p_hi = prove_sign(r, lo, hi, max_boxes=20000), prove_sign(m2, lo, hi, max_boxes=20000)
    proved = p_lo.proved and p_lo.sign > 0 and p_hi.proved and p_hi.sign > 0
    rng = np.random.default_rng(4)
    ranged = [i for i, b in enumerate(box) if b[2] > b[1]]
    corners = np.array(np.meshgrid(*[[0.0, 1.0] if i in ranged else [0.0] for i in range(len(box))], indexing="ij")).reshape(len(box), -1).T
    pts = lo + (hi - lo) * np.vstack([rng.uniform(size=(samples, len(box))), corners])
    vals = np.array(r.map(pts.shape[0])(pts.T), dtype=float).ravel()
    margin = np.where(np.isfinite(vals), np.minimum(vals, 2.0 - vals), -np.inf)
    j = int(np.argmin(margin))
    return {"proved": bool(proved), "local": not ranged, "worst": {box[i][0]: float(pts[j, i]) for i in ranged},
            "worst_ratio": float(vals[j]), "lo": float(np.nanmin(vals)), "hi": float(np.nanmax(vals)),
            "box": [b for b in box if b[2] > b[1]], "boxes": p_lo.boxes + p_hi.boxes,
            "sign_change": bool(p_lo.sign_change or p_hi.sign_change)}


def slope_range(plant, R_min: float, R_max: float, order: int = 1, bound: float | None = None, samples: int = 1000) -> dict:
    """max |dT1dot/dalpha| over :func:`ratio_box` and 0 <= alpha <= pi, from the plant's graph.

    ``samples`` random points and the box's corners give the largest sampled value and its point;
    with ``bound``, ``|dT1dot/dalpha| < bound`` is proved on the whole box by interval arithmetic
    with bisection (:func:`smcgen.core.interval.prove_sign`).  Returns ``max``, ``worst``
    ``{name: value}``, ``proved`` (None without ``bound``), ``boxes``, ``box`` (the ranged entries)
    and ``local`` (only alpha is ranged).
    """
    x, u = ca.SX.sym("x", plant.nx), ca.SX.sym("u", plant.nu)
    dd, th = ca.SX.sym("d", plant.nd), ca.SX.sym("th", len(plant.params))
    phi = plant.h(x, th)[0]
    for _ in range(int(order or 1)):
        phi = ca.mtimes(ca.jacobian(phi, x), plant.f(x, u, dd, th))
    slope = ca.fabs(ca.jacobian(phi, u)[0])
    v = ca.vertcat(x, u, dd, th)
    rb = ratio_box(plant, R_min, R_max)
    box = rb[:plant.nx] + [(s.name, 0.0, math.pi if j == 0 else 0.0, "firing-angle range") for j, s in enumerate(plant.inputs)] \
        + rb[plant.nx:]
    lo = np.array([b[1] for b in box])
    hi = np.array([b[2] for b in box])
    f = ca.Function("slope", [v], [slope])
    rng = np.random.default_rng(6)
    ranged = [i for i, b in enumerate(box) if b[2] > b[1]]
    corners = np.array(np.meshgrid(*[[0.0, 1.0] if i in ranged else [0.0] for i in range(len(box))],
                                   indexing="ij")).reshape(len(box), -1).T
    pts = lo + (hi - lo) * np.vstack([rng.uniform(size=(samples, len(box))), corners])
    vals = np.array(f.map(pts.shape[0])(pts.T), dtype=float).ravel()
    j = int(np.nanargmax(vals))
    out = {"max": float(vals[j]), "worst": {box[i][0]: float(pts[j, i]) for i in ranged}, "proved": None, "boxes": 0,
           "box": [b for b in box if b[2] > b[1]], "local": [box[i][0] for i in ranged] == [s.name for s in plant.inputs[:1]]}
    if bound is not None and math.isfinite(bound):
        proof = prove_sign(ca.Function("margin", [v], [bound - slope]), lo, hi, max_boxes=20000)
        out["proved"] = bool(proof.proved and proof.sign > 0)
        out["boxes"] = proof.boxes
    return out


def tde_ratio_condition(chi: float, R: float, facts: dict | None = None, plant=None, R_max: float | None = None) -> CheckResult:
    """0 < chi_true / chi < 2 with chi_true the plant's mean input gain (docs/equations.md#sall-tde-condition).

    ``facts`` are :func:`plant_facts` of ``plant`` (the default GTESTD plant when both are omitted).
    The ratio is bounded over the plant's declared ranges and ``R in [R, R_max]``
    (:func:`tde_ratio_range`, docs/equations.md#sall-analysis-round-two); the value reported is the
    ratio at the worst point.  With no range to bound over (a one-point box) it is the ratio at that
    point and the condition says that it is local.
    """
    plant = plant or GTESTD()
    facts = facts or plant_facts(plant)
    R_max = R_MAX.default if R_max is None else R_max
    if not R_max >= R:
        raise ParameterError(f"assumption R_max = {R_max!r} violates R_max >= R_min = {R!r}")
    g = true_gain(facts, plant, R)
    rr = tde_ratio_range(chi, plant, R, R_max, facts)
    if rr["local"]:
        ratio, ok = g / chi, 0 < g / chi < 2
        where = "; at one point only (the plant declares no range and has no disturbance): a local condition"
    else:
        ratio, ok = rr["worst_ratio"], rr["proved"]
        rngs = ", ".join(f"{n} in [{a_:g}, {b_:g}] ({src})" for n, a_, b_, src in rr["box"])
        pt = ", ".join(f"{n} = {v:.6g}" for n, v in rr["worst"].items())
        where = (f"; over {rngs}: " + ("0 < ratio < 2 proved on the whole box by interval arithmetic" if ok
                                      else "0 < ratio < 2 NOT proved on the box" + (" (the ratio changes sign inside)" if rr["sign_change"] else ""))
                 + f" ({rr['boxes']} sub-boxes); sampled ratio in [{rr['lo']:.6g}, {rr['hi']:.6g}], worst point {pt}: ratio = {ratio:.6g}")
    return CheckResult(
        "tde_gain_ratio", "0 < chi_true / chi < 2 (chi_true = mean dT1dot/dalpha of the plant over 0 < alpha < pi)", "Eq. 16-18",
        ok, value=ratio, bound=2.0, lower=0.0,
        detail=f"chi_true = {g:.5g} K/(s rad) at x0 and R = {R:g} Ohm, chi = {chi:g}{where}",
        latex=r"0<\chi_{true}/\chi<2", origin="derived",
        origin_detail=(f"plant model {facts['plant']}: chi_true = (T1dot(alpha = pi) - T1dot(alpha = 0)) / pi"
                       + ("; a local condition" if rr["local"] else "; bounded over the plant's declared ranges (smcgen.core.interval)")
                       + "; assumptions R_min, R_max"),
        assumed={"R_min": R, "R_max": R_max}, checked_along=TRAJECTORY,
        evidence=[Evidence("chi_true from the plant's dT1/dt", facts["f"] is not None, "symbolic",
                           detail=f"dT1dot/dalpha = {sp.sstr(facts['slope'])}")],
    )


# --- the TDE closed loop ---------------------------------------------------------------------------------

def tde_model(graph: StepGraph, law, keep=("G_hat",)) -> tuple[ContinuousModel, dict]:
    """The continuous-time reading shared by the TDE laws, and the symbols of the ultra-local model."""
    cm = ContinuousModel(graph, keep)
    T1, r, rdot = graph.sym("T1"), graph.sym("T1_ref"), graph.sym("T1_ref_dot")
    S = {"T1": T1, "r": r, "rdot": rdot, "T1dot": sp.Symbol("T1_dot", real=True), "G": sp.Symbol("G", real=True),
         "Gt": sp.Symbol("G_tilde", real=True), "Gh": graph.tag_symbol("G_hat"), "chi": graph.sym("chi")}
    cm.rate(r, rdot)
    cm.rate(T1, S["T1dot"])
    d = round(law.options["nu"] / law.Ts)
    deriv, u_del = tde_terms(graph, "tde", T1, d, 1, law.options["tde_scheme"])
    cm.evidence.append(prove_form(graph, "G_hat = dT1/dt(t - nu) - chi alpha(t - nu) (Eq. 18, after start-up)", "G_hat",
                                  deriv - S["chi"] * u_del, subs=cm.steady))
    return cm, S


def closed_loop(cm: ContinuousModel, S: dict, s_expr) -> tuple[sp.Expr, list]:
    """ds/dt with dT1/dt = G + chi alpha (alpha the law's tag, before limits), G = G_tilde + G_hat."""
    alpha = cm.sympy("alpha")
    sdot, missing = cm.derivative(s_expr)
    sdot = sdot.subs(S["T1dot"], S["Gt"] + S["Gh"] + S["chi"] * alpha)
    return sp.collect(sp.expand(sdot), [sp.sign(s) for s in sorted(sdot.free_symbols, key=sp.default_sort_key)]), missing


def surface_evidence(graph: StepGraph, law, cm: ContinuousModel) -> list[Evidence]:
    """Eq. (30): s = eta e + int B - eta e(0), B = Upsilon (D^phi e + sig(e)^(p/q)/iota), D^phi GL (or Oustaloup)."""
    g = graph
    e = g.sym("T1_ref") - g.sym("T1")
    eta, Ups, iota, p, q = (g.sym(n) for n in ("eta", "Upsilon", "iota", "p", "q"))
    Int = cm.integrator("gfoftsm_int", "gfoftsm_bracket", "int B: gfoftsm_int(k) = gfoftsm_int(k-1) + Ts B (running integral)")
    e0 = cm.hold("gfoftsm_e0", "e(0) held after the first sample")
    D = g.tag_symbol("gfoftsm_De")
    evs = [prove_form(g, "s = eta e + int B - eta e(0) (Eq. 30)", "s", eta * e + Int - eta * e0, keep=cm.keep,
                      extra=cm.extra, subs=cm.steady),
           prove_form(g, "B = Upsilon (D^phi e + sig(e)^(p/q) / iota) (Eq. 30)", "gfoftsm_bracket",
                      Ups * (D + sp.sign(e) * sp.Abs(e) ** (p / q) / iota), keep=["gfoftsm_De"])]
    o = law.options
    frac = o.get("fractional", "gl")
    if frac == "gl":
        evs.append(gl_evidence(g, "gfoftsm_De", g.tag("e"), "gfoftsm_De_hist", o["phi"], o["L"],
                               f"D^phi e by Grunwald-Letnikov, phi = {o['phi']:g}, memory L = {o['L']} (Eqs. 4-5)"))
    elif frac != "oustaloup":
        evs.append(Evidence("D^phi e by the SOE-GL operator (exact GL weights up to J0, a sum-of-exponentials tail)", True,
                            "structural", detail="an approximation of the GL operator of Eqs. (4)-(5); the tail is not compared here"))
    else:
        evs.append(Evidence(f"D^phi e by the Oustaloup approximation (N = {o['oustaloup_N']}, band {o['oustaloup_band']})",
                            True, "structural", detail="an approximation of Eqs. (4)-(5) inside its band; not compared with GL"))
    return evs


def _side_check(expr_a, expr_b, s, layer=0) -> bool:
    """``expr_a == expr_b`` on both sides s = +-(layer + t), t > 0 (outside the boundary layer)."""
    t = sp.Symbol("t_s", positive=True)
    for sd in (1, -1):
        if sp.piecewise_fold(sp.expand(expr_a.subs(s, sd * (layer + t)) - expr_b.subs(s, sd * (layer + t)))) != 0:
            return False
    return True


def _layer(law, graph):
    return graph.sym("Delta") if law.options.get("switching", "sign") != "sign" else sp.Integer(0)


# --- the implicit sign (docs/equations.md#sall-implicit) ------------------------------------------------

def _outside(d: dict) -> str:
    """Where the derived form equals the paper's: everywhere, outside the boundary layer, or outside the implicit layer."""
    if d.get("implicit") is not None:
        return f"equal outside the implicit layer |s| > {sp.sstr(d['implicit']['layer'])}"
    return "equal" if d["layer"] == 0 else "equal outside the boundary layer |s| > Delta"


def _implicit_sign(g: StepGraph, law, s, g0) -> dict:
    """The implicit sign of the graph: its value, the layer read off it, and the proof that it is sign(s) outside.

    The layer is ``1 / (d sw/ds)`` of the inner branch of ``sw`` (:func:`smcgen.core.analysis.implicit_layer`);
    the law's own one-step model says ``Ts (kappa + eta g0_hat)``.  ``sw = sign(s)`` for ``|s| > layer`` is
    shown symbolically with ``g0_hat >= 0`` (:func:`_nonnegative_gain` gives the evidence for it).
    """
    sw_val = g.sympy("sw", keep=["s", "g0_hat"])
    nominal = g.Ts * (g.sym("kappa") + g.sym("eta") * g0)
    layer = implicit_layer(sw_val, s, nominal)
    g0n, u = sp.Symbol("g0_hat_nonneg", nonnegative=True), sp.Symbol("u_s", positive=True)
    sw_n, layer_n = sw_val.subs(g0, g0n), layer.subs(g0, g0n)
    # s = +-layer (1 + u), u > 0: every point outside the layer
    ok = layer_n.is_positive is True and all(sp.simplify(sw_n.subs(s, side * layer_n * (1 + u)) - side) == 0 for side in (1, -1))
    ev = Evidence(f"sw(s) = sign(s) for |s| > {sp.sstr(layer)} (g0_hat >= 0)", ok, "symbolic",
                  differs="" if ok else f"sw(s) = {sp.sstr(sw_val)}, layer {sp.sstr(layer)}")
    return {"sw_val": sw_val, "layer": layer, "ev_sw": ev, "g0": g0}


def _inside_slope(sdot_full, s, layer, g0):
    """d(ds/dt)/ds of the derived ds/dt inside the implicit layer (0 < s < layer), or None when not linear there."""
    g0n, q = sp.Symbol("g0_hat_nonneg", nonnegative=True), sp.Symbol("q_s", positive=True)
    lay = layer.subs(g0, g0n)
    sd_in = sp.simplify(sdot_full.subs(g0, g0n).subs(s, lay / (1 + q)))
    sd_in = sp.expand(sd_in.subs(q, lay / s - 1))
    slope = sp.simplify(sp.diff(sd_in, s))
    return None if slope.has(s) or slope.has(sp.Min, sp.Max) else slope.subs(g0n, g0)


def _nonnegative_gain(g: StepGraph, law, ev_ad: Evidence) -> Evidence:
    """``g0_hat = W_hat^T H >= 0``: ``W_hat(0) = W0 >= 0``, ``dW_hat/dt = varsigma eta H |s|`` (``ev_ad``) and
    ``H(x) >= 0`` at 2000 random points of the graph (inputs at two scales), so the weights never decrease."""
    H = g.tag("H")
    Z, W, P = g.random_point_values(1000, seed=5)
    vals = [g.evaluate([H], Z, W * scale, P)[0] for scale in (1.0, 100.0)]
    h = np.vstack(vals)
    w0 = float(law.options.get("W0", 0.0))
    parts = [Evidence(f"W_hat(0) = W0 = {w0:g} >= 0", w0 >= 0, "symbolic", differs="" if w0 >= 0 else f"W0 = {w0:g}"),
             Evidence("dW_hat/dt = varsigma eta H(x) |s| (Eqs. 44, 46)", ev_ad.applies, "symbolic", differs=ev_ad.differs),
             Evidence("H(x) >= 0 (the B-spline RBF layer)", bool(np.all(h >= 0)), "sampled", points=h.shape[0],
                      differs="" if np.all(h >= 0) else f"H < 0 at {int(np.count_nonzero(np.any(h < 0, axis=1)))} points")]
    return combine("g0_hat >= 0 (the implicit layer Ts (kappa + eta g0_hat) >= Ts kappa)", parts)


def _implicit_conditions(imp: dict, values, a, margin: float, Ts: float, red_ev) -> list[CheckResult]:
    """Finite-step reaching of the layer and the sampled stability inside it (as for TDESlidingMode's implicit sign)."""
    c = imp["inside_slope"]
    free = {x.name for x in c.free_symbols} if c is not None else set()
    linear = c is not None and free <= set(values)
    cv = numeric(c, values) if linear else math.nan
    q = -cv * Ts
    lin_ev = Evidence("ds/dt is linear in s inside the implicit layer", linear, "symbolic",
                      differs="" if linear else f"d(ds/dt)/ds = {sp.sstr(c) if c is not None else 'not linear'}")
    width = Ts * values["kappa"]  # the layer at g0_hat = 0, its smallest width
    steps = math.floor(max(abs(a["s0"]) - width, 0.0) / (Ts * margin)) + 2 if margin > 0 else math.inf
    return [
        CheckResult("discrete_boundary_layer", "-Ts d(ds/dt)/ds < 2 inside the implicit layer (sampled implicit switching is stable)",
                    "sampled boundary layer", 0 < q < 2.0 and imp["ev_sw"].applies, value=q, bound=2.0,
                    detail=(f"inside |s| < {sp.sstr(imp['layer'])} the derived ds/dt has slope d(ds/dt)/ds = "
                            f"{sp.sstr(c) if c is not None else '(not linear)'}: s_(k+1) = (1 + Ts ({cv:.6g})) s_k - Ts eta G_tilde, "
                            f"Ts = {Ts:g} s"),
                    latex=r"T_s(\kappa+\eta\hat g_0)/(T_s(\kappa+\eta\hat g_0)) < 2", origin="derived",
                    origin_detail="the derived ds/dt inside the implicit layer of width Ts (kappa + eta g0_hat), read off the graph",
                    evidence=[imp["ev_sw"], imp["ev_nonneg"], lin_ev]),
        CheckResult("finite_step_reaching", "k_r <= floor((|s(0)| - Ts kappa) / (Ts margin)) + 2 samples to the implicit layer",
                    "implicit reaching", margin > 0, value=float(steps),
                    detail=(f"informational (not required): |s(0)| = {abs(a['s0']):.6g}, smallest layer Ts kappa = {width:.6g}, "
                            f"Ts margin = {Ts * margin:.6g} per sample (margin of negative_definite)"),
                    required=False, origin="derived", origin_detail="the derived margin outside the implicit layer and its width",
                    assumed={"s0": a["s0"], "sigma_a_max": a["sigma_a_max"]}, evidence=list(red_ev)),
    ]


# --- the analyses -------------------------------------------------------------------------------------------

class _GTESTDAnalysis(Analysis):
    def __init__(self, law, plant=None):
        super().__init__(law, plant or GTESTD())

    def facts(self):
        return self.derived["facts"]

    def _a(self, assumptions, pset):
        return pset.resolve(f"{self.law.title} assumptions", assumptions)

    def bounds(self, values, assumptions=None):
        chi, Ts = values["chi"], self.law.Ts
        a = self._a(assumptions, self.law.assumptions)
        out = [Bound("R (filament resistance, min)", a["R_min"], "Ohm", lambda run, law, v: run["R"], kind="min",
                     used_by="tde_gain_ratio (R_min)"),
               Bound("R (filament resistance, max)", a["R_max"], "Ohm", lambda run, law, v: run["R"], used_by="tde_gain_ratio (R_max)")]
        if "G_tilde_max" in a:
            out.append(Bound("G_tilde = G - G_hat", a["G_tilde_max"], "K/s", lambda run, law, v: tde_error(run, chi, Ts),
                             used_by="reaching (G_tilde_max)"))
        return out


def tde_error(r, chi: float, Ts: float) -> np.ndarray:
    """G_tilde(k) = G(k) - G_hat(k), G(k) = (T1(k+1) - T1(k))/Ts - chi alpha(k): the sample's own lumped term."""
    T = r.x[:, 0]
    return (T[1:] - T[:-1]) / Ts - chi * r["alpha"] - r["G_hat"]


class ProposedAnalysis(_GTESTDAnalysis):
    """TDE-ANNGFOFTSMC-MFIPIDC: Eqs. (30), (44)-(62) derived from the law graph."""

    def derive(self, g: StepGraph) -> dict:
        law = self.law
        implicit = law.options.get("discretisation") == "implicit"
        cm, S = tde_model(g, law, keep=("G_hat", "s", "g0_hat") + (("sw",) if implicit else ()))
        evs = surface_evidence(g, law, cm)
        s = g.tag_symbol("s")
        s_expr = cm.sympy("s")
        sdot, missing = closed_loop(cm, S, s_expr)
        by_value = cancel_by_value(cm, sdot, ["G_hat"])  # G_hat used in an equal, rebuilt form cancels by value
        if by_value is not sdot:
            sdot = sp.collect(by_value, [sp.sign(x) for x in sorted(by_value.free_symbols, key=sp.default_sort_key)])
        g0 = g.tag_symbol("g0_hat")
        imp = _implicit_sign(g, law, s, g0) if implicit else None
        sdot_full = sdot
        if imp is not None:  # outside its layer the implicit sw is sign(s) (proved on the graph): the Lyapunov argument there
            sw = g.tag_symbol("sw")
            sdot_full = sp.expand(sdot.subs(sw, imp["sw_val"]))
            sdot = sp.expand(sdot.subs(sw, sp.sign(s)))
            imp["inside_slope"] = _inside_slope(sdot_full, s, imp["layer"], g0)
        # adaptation: dW_hat/dt read off the weights' update, g0_hat = W_hat^T H
        W = g.slot_symbols["W_hat"]
        W = W if isinstance(W, list) else [W]
        H = g.tag_symbol("H")
        H = H if isinstance(H, list) else [H]
        rates = [sp.expand(cm.g.sympy((g.next("W_hat")[i] - g.slots["W_hat"].sym[i]) / g.Ts, ["H", "s"]))
                 for i in range(len(W))]
        ev_g0 = prove_form(g, "g0_hat = W_hat^T H(x) (Eq. 44)", "g0_hat", sum(w * h for w, h in zip(W, H)), keep=["H"])
        varsigma, eta, kappa = g.sym("varsigma"), g.sym("eta"), g.sym("kappa")
        ev_ad = prove_form(g, "dW_hat/dt = varsigma eta H(x) |s| (Eqs. 44, 46)", (g.next("W_hat") - g.slots["W_hat"].sym) / g.Ts,
                           [varsigma * eta * h * sp.Abs(s) for h in H], keep=["H", "s"])
        Ws = [sp.Symbol(f"Wstar_{i}", real=True) for i in range(len(W))]
        V = s**2 / 2 + sum((ws - w) ** 2 for ws, w in zip(Ws, W)) / (2 * varsigma)  # Eq. (50), the paper's V
        Vdot = s * sdot - sum((ws - w) * rw for ws, w, rw in zip(Ws, W, rates)) / varsigma
        Vdot = sp.expand(Vdot.subs(g0, sum(w * h for w, h in zip(W, H))))
        sigma_a = sp.Symbol("sigma_a_max", nonnegative=True)
        WH = sum(ws * h for ws, h in zip(Ws, H))
        Gt = S["Gt"]
        paper53 = -eta * Gt * s - kappa * sp.Abs(s) - eta * WH * sp.Abs(s)
        layer = _layer(law, g)
        eq53 = _side_check(Vdot, paper53, s, layer)
        params = [g.sym(n) for n in law.params.names]
        red = reaching(Vdot / s, s, [Bounded(Gt, WH + sigma_a)], layer, allowed=params + [sigma_a],
                       what="dV/dt <= -(margin) |s| for |s| > layer, |G_tilde| <= W*^T H + sigma_a (Eq. 44, 54)")
        thr = None
        if red.eta is not None:
            sol = sp.solve(sp.Eq(red.eta, 0), sigma_a)
            thr = sp.simplify(sol[0]) if sol else None
        sdot_paper = -eta * Gt - (kappa + eta * g0) * sp.sign(s)
        if imp is not None:
            imp["ev_nonneg"] = _nonnegative_gain(g, law, ev_ad)
        split = lumped_split(sdot, s, {"G_hat": S["Gh"]}, [Bounded(Gt, WH + sigma_a)], params + [sigma_a, g0])
        return {"split": split, "facts": plant_facts(self.plant), "sdot": sdot_full, "sdot_sign": sdot, "missing": missing,
                "evidence": cm.evidence + evs, "ev_g0": ev_g0, "ev_ad": ev_ad,
                "V": V, "Vdot": Vdot, "Vdot_abs": sp.expand(paper53) if eq53 else Vdot, "eq53": eq53, "red": red,
                "eta_V": red.eta if red.eta is not None else sp.nan, "threshold": thr, "sigma_a": sigma_a,
                "sdot_paper_ok": _side_check(sdot, sdot_paper, s, layer), "layer": layer, "implicit": imp}

    def conditions(self, values, assumptions=None):
        a = self._a(assumptions, ASSUMPTIONS)
        d = self.derived
        facts = self.facts()
        base = d["evidence"]
        loop_ev = [combine("closed-loop sliding dynamics from the law graph", base)]
        if d["missing"]:
            loop_ev.append(Evidence("ds/dt complete", False, differs=f"no rate for {', '.join(map(str, d['missing']))}"))
        eta, varsigma = values["eta"], values["varsigma"]
        sa = a["sigma_a_max"]
        red = d["red"]
        out = [relative_degree_check(self.law, facts), tde_ratio_condition(values["chi"], a["R_min"], facts, self.plant, R_max=a["R_max"])]
        out.append(CheckResult(
            "closed_loop_surface", f"ds/dt = {sp.sstr(d['sdot'])}", "Eq. 31, 49", not d["missing"],
            detail="alpha of the law substituted into ds/dt with dT1/dt = G + chi alpha, G = G_tilde + G_hat",
            origin="derived", origin_detail="law graph (s, B, G_hat, g0_hat, alpha) + ultra-local model of the plant",
            evidence=loop_ev, paper="ds/dt = -eta G_tilde - (kappa + eta W_hat^T H) sign(s) (Eq. 49 in Eq. 31)",
            paper_relation=("differs" if not d["sdot_paper_ok"] else _outside(d))))
        out.append(CheckResult(
            "lyapunov_derivative", "dV/dt (V of Eq. 50 along the derived closed loop) = Eq. (53)", "Eq. 50-53", bool(d["eq53"]),
            detail=f"derived dV/dt = {sp.sstr(d['Vdot'])}", latex=r"\dot V = -\eta\tilde G s-\kappa|s|-\eta W^{*T}H(x)|s|",
            origin="derived", origin_detail="law graph: ds/dt, dW_hat/dt from the weights' update, g0_hat = W_hat^T H",
            evidence=loop_ev + [d["ev_g0"], d["ev_ad"]],
            paper="dV/dt = -eta G_tilde s - kappa |s| - eta W*^T H |s| (Eq. 53)",
            paper_relation=("differs" if not d["eq53"] else _outside(d))))
        red_ev = loop_ev + [d["ev_g0"], d["ev_ad"], red.evidence]
        imp = d["implicit"]
        if imp is not None:  # the argument holds outside the implicit layer, where sw = sign(s) with g0_hat >= 0
            red_ev += [imp["ev_sw"], imp["ev_nonneg"]]
        thr = d["threshold"]
        if thr is not None:
            bound = numeric(thr, values)
            ok = sa < bound and all(e.applies for e in red_ev)
            stmt = f"sigma_a,max < {_pretty(thr)}"
        else:
            bound, ok, stmt = None, False, "sigma_a,max < (no threshold: the Lyapunov bound does not apply)"
        out.append(CheckResult(
            "negative_definite", stmt, "Eq. 55", ok, value=sa, bound=bound,
            detail=(f"derived: dV/dt <= -({sp.sstr(d['eta_V'])}) |s| for |G_tilde| <= W*^T H + sigma_a" if thr is not None
                    else red.evidence.differs) + "; lumped term G = G_hat + G_tilde: " + d["split"]["text"],
            latex=r"\sigma_{a,\max} < \kappa/\eta", origin="derived",
            origin_detail="worst case of the derived dV/dt over the TDE error bound of Eq. (44)",
            assumed={"sigma_a_max": sa, **remainder_assumption(d["split"])}, checked_along=TRAJECTORY, evidence=red_ev,
            paper="sigma_a,max < kappa/eta (Eq. 55)",
            paper_relation=threshold_relation(thr, KAPPA / ETA, {**values, "sigma_a_max": sa}, side="upper")))
        margin = (bound - sa) * eta if thr is not None and ok else -1.0
        V0 = a["s0"] ** 2 / 2 + a["W_star_norm"] ** 2 / (2 * varsigma)
        ts = math.sqrt(2.0) * math.sqrt(V0) / (margin * a["theta0"]) if margin > 0 else math.inf
        out.append(CheckResult(
            "settling_time_bound", "t_s <= sqrt(2) V0^(1/2) / ((kappa - eta sigma_a,max) theta0)", "Eq. 59", margin > 0, value=ts,
            detail=f"V0 = s0^2/2 + ||W*||^2/(2 varsigma) = {V0:.6g}; t_s <= {ts:.6g} s (margin from the derived bound)",
            latex=r"t_s \le \frac{\sqrt2 V_0^{1/2}}{(\kappa-\eta\sigma_a)\theta_0}", origin="paper",
            origin_detail="Eq. (59) as printed, with the derived margin", assumed={k: a[k] for k in ("W_star_norm", "theta0", "s0")},
            evidence=red_ev))
        tr = abs(a["s0"]) / margin if margin > 0 else math.inf
        out.append(CheckResult(
            "reaching_time_bound", "t_r <= |s(0)| / (derived margin of dV/dt <= -margin |s|)", "Eq. 62", margin > 0, value=tr,
            detail=(f"informational (not required: a time estimate, the stability condition is negative_definite): "
                    f"t_r <= {tr:.6g} s with the derived margin {margin:.6g} and s(0) = {a['s0']!r} "
                    "(the global surface starts on s = 0)"),
            latex=r"t_r \le |s(0)|/\kappa", required=False, origin="derived",
            origin_detail="the margin of the derived dV/dt over the TDE error bound; Eq. (62) prints kappa",
            assumed={"s0": a["s0"], "sigma_a_max": sa}, evidence=red_ev, paper="t_r <= |s(0)| / kappa (Eq. 62)",
            paper_relation=threshold_relation(d["eta_V"], KAPPA, {**values, "sigma_a_max": sa}, side="lower")))
        if imp is not None:
            out += _implicit_conditions(imp, values, a, margin, self.law.Ts, red_ev)
        p, q = values["p"], values["q"]
        odd = int(p) % 2 == 1 and int(q) % 2 == 1
        out.append(CheckResult(
            "p_q_odd", "p, q positive odd integers (paper's wording)", "Eq. 30", odd,
            detail=(f"p = {p:g}, q = {q:g}: the paper's own Table 2 has even p; smcgen uses sig(e)^(p/q), "
                    "real and sign-preserving for any p > q > 0, so this is reported, not enforced"),
            required=False, origin="paper", origin_detail="Eq. (30) wording",
            evidence=[e for e in base if e.what.startswith("B =")]))
        return out

    def sampled(self, values, assumptions=None):
        """The sampled law of s (docs/equations.md#sall-sampled-law): Euler of the ultra-local model, alpha held over Ts.

        The ideal-weights case of Eq. (55): g0_hat = W_hat^T H has learned W*^T H, so the remaining
        |G_tilde - g0_hat| <= sigma_a,max; read with g0_hat = 0 and |G_tilde| <= sigma_a,max.
        """
        a = self._a(assumptions, ASSUMPTIONS)
        d = self.derived
        syms = {x.name: x for x in d["sdot"].free_symbols}
        if "G_tilde" not in syms or "s" not in syms:
            return []
        sdot = d["sdot"].subs({syms[n]: 0 for n in ("g0_hat",) if n in syms})
        sat = self.law.options.get("switching", "sign") != "sign"
        return [sampled_sign_law("s", sdot, syms["s"], [Bounded(syms["G_tilde"], sp.Symbol("sigma_a_max"))],
                                 {**values, "sigma_a_max": a["sigma_a_max"]}, self.law.Ts, max(abs(a["s0"]), 1.0),
                                 "explicit Euler of the ultra-local model dT1/dt = G + chi alpha with alpha held over Ts (the "
                                 f"derived ds/dt), g0_hat = 0 and |G_tilde| <= sigma_a,max = {a['sigma_a_max']:g} (the ideal "
                                 "weights of Eq. 55), |s| up to max(|s(0)|, 1) K",
                                 band_limit=values["Delta"] if sat else None)]

    def reaching(self, values, assumptions=None):
        a = self._a(assumptions, ASSUMPTIONS)
        layer = values["Delta"] if self.law.options.get("switching", "sign") != "sign" else 0.0
        return Reaching(["s"], [values["kappa"] - values["eta"] * a["sigma_a_max"]], [layer],
                        "s ds/dt <= -(kappa - eta sigma_a,max) |s|")

    def bounds(self, values, assumptions=None):
        a = self._a(assumptions, ASSUMPTIONS)
        chi, Ts = values["chi"], self.law.Ts
        return super().bounds(values, assumptions) + [
            Bound("sigma_a = |G_tilde| - g0_hat", a["sigma_a_max"], "K/s",
                  lambda run, law, v: np.maximum(np.abs(tde_error(run, chi, Ts)) - run["g0_hat"], 0.0),
                  used_by="negative_definite (sigma_a_max)")]


class _ReachingTDEAnalysis(_GTESTDAnalysis):
    """Shared by TDE-GTSMC and TDE-GFOFTSMC: ds/dt derived, s ds/dt <= -eta |s| over |G_tilde| <= G_tilde_max."""

    paper_sdot = None
    bracket = "gfoftsm_bracket"  # the tag of the surface integrand B

    def surface(self, g, cm):  # pragma: no cover - written by a subclass
        raise NotImplementedError

    def derive(self, g: StepGraph) -> dict:
        cm, S = tde_model(g, self.law, keep=("G_hat", "s", self.bracket))
        evs = self.surface(g, cm)
        s = g.tag_symbol("s")
        sdot, missing = closed_loop(cm, S, cm.sympy("s"))
        Gmax = sp.Symbol("G_tilde_max", nonnegative=True)
        params = [g.sym(n) for n in self.law.params.names]
        red = reaching(sdot, s, [Bounded(S["Gt"], Gmax)], 0, allowed=params + [Gmax])
        paper = self.paper_sdot(g, S)
        thr = sp.solve(sp.Eq(red.eta, 0), Gmax) if red.eta is not None else []  # the G_tilde_max threshold, once per graph
        return {"facts": plant_facts(self.plant), "sdot": sdot, "missing": missing, "evidence": cm.evidence + evs, "red": red, "Gmax": Gmax,
                "thr": sp.simplify(thr[0]) if thr else None, "paper_ok": _side_check(sdot, paper, s), "paper": paper}

    def reaching_check(self, values, a) -> CheckResult:
        d = self.derived
        red = d["red"]
        loop_ev = [combine("closed-loop sliding dynamics from the law graph", d["evidence"])]
        if red.eta is None:
            return CheckResult("reaching", "s ds/dt <= -eta |s| (does not apply)", "Lyapunov", False, detail=red.evidence.differs,
                               origin="derived", evidence=loop_ev + [red.evidence])
        sub = {sym: values[sym.name] for sym in red.eta.free_symbols if sym.name in values}
        thr = d["thr"]
        bound = float(thr.subs(sub)) if thr is not None else None
        gmax = a["G_tilde_max"]
        return CheckResult(
            "reaching", f"G_tilde_max < {_pretty(thr)}  (s ds/dt <= -({sp.sstr(red.eta)}) |s|)", "Lyapunov, V = s^2/2",
            bound is not None and gmax < bound, value=gmax, bound=bound,
            detail=f"derived from ds/dt = {sp.sstr(d['sdot'])}; t_r <= |s| / (eta)", origin="derived",
            origin_detail="worst case of the derived s ds/dt over |G_tilde| <= G_tilde_max", assumed={"G_tilde_max": gmax},
            checked_along=TRAJECTORY, evidence=loop_ev + [red.evidence], latex=r"\tilde G_{\max} < \ldots")

    def threshold(self):
        """The derived threshold on G_tilde_max (SymPy), or None when the reaching argument does not apply."""
        return self.derived["thr"]

    def printed_relation(self, values, printed) -> str:
        """The printed bound on G_tilde_max against the derived threshold (:func:`threshold_relation`)."""
        thr = self.threshold()
        names = {x.name: x for x in (thr.free_symbols if thr is not None else ())}
        printed = sp.sympify(printed).subs({x: names[x.name] for x in sp.sympify(printed).free_symbols if x.name in names})
        rel = threshold_relation(thr, printed, values, side="upper")
        return (f"{rel}: the printed G_tilde_max <= {sp.sstr(printed)} against the derived G_tilde_max < "
                f"{sp.sstr(thr) if thr is not None else '(none)'}")

    def loop_check(self, eq: str, paper: str) -> CheckResult:
        d = self.derived
        loop_ev = [combine("closed-loop sliding dynamics from the law graph", d["evidence"])]
        return CheckResult("closed_loop_surface", f"ds/dt = {sp.sstr(d['sdot'])}", eq, not d["missing"],
                           detail="alpha of the law substituted into ds/dt with dT1/dt = G + chi alpha, G = G_tilde + G_hat",
                           origin="derived", origin_detail="law graph + ultra-local model of the plant", evidence=loop_ev,
                           paper=paper, paper_relation="equal" if d["paper_ok"] else "differs")

    def eta_value(self, values, a) -> float:
        red = self.derived["red"]
        if red.eta is None:
            return float("nan")
        vals = {**values, "G_tilde_max": a["G_tilde_max"]}
        return float(red.eta.subs({s: vals[s.name] for s in red.eta.free_symbols}))

    def reaching(self, values, assumptions=None):
        a = self._a(assumptions, BOUND_ASSUMPTIONS)
        return Reaching(["s"], [self.eta_value(values, a)], [0.0], "s ds/dt <= -eta |s|")


class GTSMCAnalysis(_ReachingTDEAnalysis):
    """TDE-GTSMC-MFIPIDC: Eqs. (65)-(67)."""

    bracket = "gtsm_term"

    @staticmethod
    def paper_sdot(g, S):
        return -S["Gt"] - g.sym("kappa") * sp.sign(g.tag_symbol("s"))

    def surface(self, g, cm):
        e = g.sym("T1_ref") - g.sym("T1")
        Int = cm.integrator("gtsm_int", "gtsm_term", "int B: gtsm_int(k) = gtsm_int(k-1) + Ts B")
        e0 = cm.hold("gtsm_e0", "e(0) held after the first sample")
        mu, n, m = g.sym("mu"), g.sym("n"), g.sym("m")
        return [prove_form(g, "s = e + int B - e(0) (Eq. 65)", "s", e + Int - e0, keep=cm.keep, extra=cm.extra, subs=cm.steady),
                prove_form(g, "B = mu sig(e)^(n/m) (Eq. 65)", "gtsm_term", mu * sp.sign(e) * sp.Abs(e) ** (n / m))]

    def conditions(self, values, assumptions=None):
        a = self._a(assumptions, BOUND_ASSUMPTIONS)
        facts = self.facts()
        return [relative_degree_check(self.law, facts), self.loop_check("Eq. 66", "ds/dt = -G_tilde - kappa sign(s) (Eq. 66)"),
                self.reaching_check(values, a), tde_ratio_condition(values["chi"], a["R_min"], facts, self.plant, R_max=a["R_max"])]


class GFOFTSMCAnalysis(_ReachingTDEAnalysis):
    """TDE-GFOFTSMC-MFIPIDC: Eqs. (27)-(41)."""

    @staticmethod
    def paper_sdot(g, S):
        return -g.sym("eta") * S["Gt"] - (g.sym("kappa") + g.sym("eta") * g.sym("g0")) * sp.sign(g.tag_symbol("s"))

    def surface(self, g, cm):
        return surface_evidence(g, self.law, cm)

    def conditions(self, values, assumptions=None):
        a = self._a(assumptions, BOUND_ASSUMPTIONS)
        facts = self.facts()
        d = self.derived
        g0 = values["g0"]
        loop_ev = [combine("closed-loop sliding dynamics from the law graph", d["evidence"])]
        return [
            relative_degree_check(self.law, facts),
            self.loop_check("Eq. 36-41", "ds/dt = -eta G_tilde - (kappa + eta g0) sign(s) (Eq. 41 in Eq. 31)"),
            self.reaching_check(values, a),
            CheckResult(
                "switching_gain_bound", "g0 >= |G_tilde|max (Assumption 5)", "Eq. 37-40", g0 >= a["G_tilde_max"],
                value=a["G_tilde_max"], bound=g0, detail="then s ds/dt <= -kappa |s| and t_r <= |s(0)| / kappa = 0 (s(0) = 0)",
                latex=r"g_0\ge|\tilde G|_{\max}", origin="paper", origin_detail="Eqs. (37)-(40) as printed",
                assumed={"G_tilde_max": a["G_tilde_max"]}, checked_along=TRAJECTORY, evidence=loop_ev,
                paper="g0 >= |G_tilde|max (Eq. 37-40)",
                paper_relation=self.printed_relation(values, sp.Symbol("g0", positive=True))),
            tde_ratio_condition(values["chi"], a["R_min"], facts, self.plant, R_max=a["R_max"]),
        ]


class MFIPIDCAnalysis(_GTESTDAnalysis):
    """TDE-MFIPIDC: the error dynamics (Eqs. 23-26) derived from the law graph; no sliding variable."""

    def derive(self, g: StepGraph) -> dict:
        cm, S = tde_model(g, self.law)
        cm.backward_difference("edot", "T1", "T1_prev", reference=S["rdot"], derivative=S["T1dot"])
        Int = cm.integrator("int_e", g.sym("T1_ref") - g.sym("T1"), "int e: int_e(k) = int_e(k-1) + Ts e")
        alpha = cm.sympy("alpha")
        # the algebraic loop of the derivative term: dT1/dt = G + chi alpha(dT1/dt)
        T1dot = S["T1dot"]
        sol = sp.solve(sp.Eq(T1dot, S["Gt"] + S["Gh"] + S["chi"] * alpha), T1dot)
        ev = list(cm.evidence)
        if len(sol) != 1:
            return {"facts": plant_facts(self.plant), "poly": None,
                    "evidence": ev + [Evidence("error dynamics", False, differs="dT1/dt not solvable")]}
        e = sp.Symbol("e", real=True)
        edot = sp.expand((S["rdot"] - sol[0]).subs(g.sym("T1"), g.sym("T1_ref") - e))
        lam = sp.Symbol("lambda")
        A = sp.Matrix([[sp.diff(e, Int), sp.diff(e, e)], [sp.diff(edot, Int), sp.diff(edot, e)]])  # d/dt (I, e)
        rest = sp.simplify(edot - A[1, 0] * Int - A[1, 1] * e)
        poly = sp.Poly(sp.factor(sp.expand((lam * sp.eye(2) - A).det())), lam)
        num = sp.fraction(sp.together(poly.as_expr()))[0]
        char = sp.Poly(sp.expand(num), lam)
        stray = rest.free_symbols - {S["Gt"]} - {g.sym(n) for n in self.law.params.names}
        ev.append(Evidence("de/dt linear in (int e, e) plus the TDE error", not stray, "symbolic",
                           differs=f"terms in {', '.join(map(str, stray))}" if stray else "", detail=f"de/dt = {sp.sstr(edot)}"))
        return {"facts": plant_facts(self.plant), "poly": char, "edot": edot, "evidence": ev}

    def conditions(self, values, assumptions=None):
        a = self._a(assumptions, PLANT_ASSUMPTIONS)
        d = self.derived
        facts = self.facts()
        ev = [combine("error dynamics from the law graph", d["evidence"])]
        if d["poly"] is None:
            hur = CheckResult("error_dynamics_hurwitz", "error dynamics (does not apply)", "Eq. 23-26", False, evidence=ev,
                              origin="derived")
        else:
            coeffs = d["poly"].all_coeffs()
            sub = {s: values[s.name] for c in coeffs for s in c.free_symbols if s.name in values}
            col = [float(x.subs(sub)) for x in routh_hurwitz(coeffs)]
            num = [float(c.subs(sub)) for c in coeffs]
            ok = all(c > 0 for c in col) or all(c < 0 for c in col)
            hur = CheckResult(
                "error_dynamics_hurwitz", f"{sp.sstr(d['poly'].as_expr())} Hurwitz (Routh: first column of one sign)", "Eq. 23-26",
                ok, value=0.0, bound=min(abs(c) for c in col), detail=f"coefficients {num}; Routh column {col}; de/dt = {sp.sstr(d['edot'])}",
                latex=r"(1+K_d)s^2+K_ps+K_i\ \mathrm{Hurwitz}", origin="derived",
                origin_detail="law graph (alpha, int e, the backward difference) + ultra-local model; characteristic polynomial of d/dt (int e, e)",
                evidence=ev, paper="(1 + K_d) s^2 + K_p s + K_i (Eqs. 24-25)",
                paper_relation="equal" if sp.simplify(d["poly"].as_expr() - ((1 + sp.Symbol("K_d", positive=True)) * sp.Symbol("lambda") ** 2
                                                                            + sp.Symbol("K_p", positive=True) * sp.Symbol("lambda")
                                                                            + sp.Symbol("K_i", positive=True))) == 0 else "differs")
        return [relative_degree_check(self.law, facts), hur, tde_ratio_condition(values["chi"], a["R_min"], facts, self.plant, R_max=a["R_max"])]


class PIDAnalysis(_GTESTDAnalysis):
    """Traditional PID (Eq. 63): the fast loop its derivative path closes through the plant slope.

    Derived from the law's graph: the step linearised in its memory and in the measurement T1 (with
    K_tp = K_ti = 0, K_td = 1: the derivative path alone) gives the transfer function H(z) from T1
    to alpha, whatever the derivative's discretisation (the one-sample difference, or the filtered
    N s/(s + N) by any method).  Closed with the plant linearised at a slope g = dT1dot/dalpha
    (from the plant's graph), T(k+1) = T(k) + Ts g alpha(k), the characteristic equation is
    (z - 1) - Ts K H(z) = 0 with K = K_td g; after the plant integrator's pole z = 1 cancels the
    derivative's zero, a first-order derivative path leaves one pole z_D(K); |z_D| < 1 gives
    K_lo < K < K_hi.  With K_td <= 0 and g in [-max|g|, 0], K lies in [0, |K_td| max|g|].
    """

    def derive(self, g: StepGraph) -> dict:
        law = self.law
        b = g.step
        slots = list(g.slots.values())  # the updates where alpha is within its limits
        z = ca.vertcat(*[sl.sym for sl in slots]) if slots else ca.SX(0, 1)
        znext = ca.vertcat(*[sl.next for sl in slots]) if slots else ca.SX(0, 1)
        alpha = g.tag("alpha")
        T1 = b.inp.T1
        f = ca.Function("lin", [z, b.w_vec, b.p_vec], [ca.jacobian(znext, z), ca.jacobian(znext, T1), ca.jacobian(alpha, z),
                                                          ca.jacobian(alpha, T1)])
        z0 = law.initial_state(law.resolve())
        if "k" in g.slots:
            names = [sl.name for sl in law.slots]
            off = sum(sl.size for sl in law.slots[: names.index("k")])
            z0[off] = STEADY_K
        p = law.pvec({**law.resolve(), "K_tp": 0.0, "K_ti": 0.0, "K_td": 1.0})
        def exact(v):  # the double itself, as an exact rational (cancellations stay exact)
            return sp.Rational(*float(v).as_integer_ratio())

        A, B, C, D = (sp.Matrix(np.atleast_2d(np.array(m, dtype=float))).applyfunc(exact)
                      for m in f(z0, np.zeros(law.nw), p))
        zs, K = sp.Symbol("z"), sp.Symbol("K", real=True)
        n = A.shape[0]
        H = sp.cancel(sp.together((C * (zs * sp.eye(n) - A).adjugate() * B)[0, 0] / (zs * sp.eye(n) - A).det() + D[0, 0]))
        num, den = (np.array([float(c) for c in sp.Poly(x, zs).all_coeffs()]) for x in sp.fraction(H))
        # minimal transfer function: pole-zero pairs that coincide to rounding (modes of memory the
        # derivative path does not use, the one-ulp products of the discretisation) cancel
        zr, pr = list(np.roots(num)), list(np.roots(den))
        gain = num[0] / den[0]
        for zi in list(zr):
            j = next((j for j, pj in enumerate(pr) if abs(zi - pj) <= 1e-9 * max(1.0, abs(pj))), None)
            if j is not None:
                zr.remove(zi)
                pr.pop(j)
        one = next((zi for zi in zr if abs(zi - 1.0) <= 1e-9), None)  # the derivative's zero at z = 1
        cancelled = one is not None
        if cancelled:
            zr.remove(one)
        nr = sp.Float(float(np.real(gain)), 17) * sp.prod([zs - sp.Float(float(np.real(x)), 17) for x in zr])
        dr = sp.prod([zs - sp.Float(float(np.real(x)), 17) for x in pr])
        Ts = sp.Float(law.Ts, 17)
        # (z - 1) den - Ts K num = 0 with the factor (z - 1) of num removed against the plant's integrator
        rest = sp.Poly(sp.expand(dr - Ts * K * nr) if cancelled else sp.expand((zs - 1) * dr - Ts * K * nr), zs)
        out = {"facts": plant_facts(self.plant), "H": sp.nsimplify(nr * (zs - 1) / dr, tolerance=1e-12, rational=False)
               if cancelled else nr / dr, "cancelled": bool(cancelled)}
        if rest.degree() == 1:
            zD = sp.simplify(sp.solve(rest.as_expr(), zs)[0])
            K_lo = sp.solve(sp.Eq(zD, 1), K)
            K_hi = sp.solve(sp.Eq(zD, -1), K)
            out.update({"pole": zD, "K_lo": K_lo[0] if K_lo else None, "K_hi": K_hi[0] if K_hi else None,
                        "decreasing": bool(sp.diff(zD, K).is_negative), "first_order": True})
        else:
            out.update({"pole": None, "K_lo": None, "K_hi": None, "decreasing": False, "first_order": False,
                        "degree": rest.degree()})
        return out

    def conditions(self, values, assumptions=None):
        a = self._a(assumptions, PLANT_ASSUMPTIONS)
        d = self.derived
        facts = self.facts()
        smax, how = max_slope(facts, self.plant, a["R_min"])
        loop = abs(values["K_td"]) * smax
        o = self.law.options
        form = o.get("filter_method", "backward_euler") if o.get("derivative", "unfiltered") == "filtered" else "unfiltered"
        ev = Evidence("the derivative path is first order and its zero cancels the plant integrator (z = 1)",
                      bool(d["first_order"] and d["cancelled"]), "symbolic",
                      differs="" if d["first_order"] and d["cancelled"] else "higher-order derivative path",
                      detail=f"H(z) = {sp.sstr(d['H'])}")
        if d["first_order"] and d["K_hi"] is not None:
            K_hi, K_lo = float(d["K_hi"]), float(d["K_lo"])
            pole = float(d["pole"].subs(sp.Symbol("K", real=True), loop))
            ok = K_lo < 0.0 and loop < K_hi and d["decreasing"]
        else:
            K_hi, K_lo, pole, ok = math.nan, math.nan, math.nan, False
        # over the plant's declared ranges and R in [R_min, R_max] (docs/equations.md#sall-analysis-round-two)
        Ktd = abs(values["K_td"])
        sr = slope_range(self.plant, a["R_min"], a["R_max"], facts["order"],
                         bound=K_hi / Ktd if Ktd > 0 and math.isfinite(K_hi) else None)
        how = f"at R = {a['R_min']:g} Ohm, {how}"
        if sr["max"] > smax:
            smax, how = sr["max"], "the largest sampled over the box below"
            loop = Ktd * smax
            ok = ok and loop < K_hi
        ok = ok and sr["proved"] is not False
        rngs = ", ".join(f"{n} in [{a_:g}, {b_:g}] ({src})" for n, a_, b_, src in sr["box"])
        pt = ", ".join(f"{n} = {v:.6g}" for n, v in sr["worst"].items())
        over = (f"; over {rngs}: " + ("|K_td| |dTdot1/dalpha| < K_hi proved on the whole box by interval arithmetic"
                                      if sr["proved"] else "|K_td| |dTdot1/dalpha| < K_hi NOT proved on the box"
                                      if sr["proved"] is False else "no bound to prove")
                + f" ({sr['boxes']} sub-boxes); largest sampled |dTdot1/dalpha| = {sr['max']:.6g} at {pt}")
        text = ("|K_td| max|dTdot1/dalpha| < 1 (the measured-derivative loop must contract)" if form == "unfiltered" else
                f"|K_td| max|dTdot1/dalpha| < {K_hi:.6g} (filtered-derivative loop pole inside the unit circle, {form})")
        return [
            relative_degree_check(self.law, facts),
            CheckResult(
                "derivative_loop", text, "Eq. 3, 63", ok, value=loop, bound=K_hi,
                detail=(f"dTdot1/dalpha = {sp.sstr(facts['slope'])} (plant), max over 0 <= alpha <= pi = {smax:.4g} K/(s rad) "
                        f"({how}); H(z) = alpha/T1 of the law's derivative path = {sp.sstr(d['H'])}; "
                        f"pole z_D(K) = {sp.sstr(d['pole'])} = {pole:.6g} at K = {loop:.6g}; stable for {K_lo:.6g} < K < {K_hi:.6g}"
                        + over),
                latex=r"|K_{td}|\max_\alpha|\partial\dot T_1/\partial\alpha|<K_{hi}", origin="derived",
                origin_detail=("law graph (the derivative path linearised) + plant model (dT1dot/dalpha), bounded over the "
                               "plant's declared ranges (smcgen.core.interval)"),
                assumed={"R_min": a["R_min"], "R_max": a["R_max"]}, checked_along=TRAJECTORY, evidence=[ev, d["outputs"], *d["roles"]]),
        ]

    def bounds(self, values, assumptions=None):
        a = self._a(assumptions, PLANT_ASSUMPTIONS)
        return [Bound("R (filament resistance, min)", a["R_min"], "Ohm", lambda run, law, v: run["R"], kind="min",
                      used_by="derivative_loop (R_min)")]
