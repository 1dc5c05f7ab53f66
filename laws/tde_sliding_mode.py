"""Generic time-delay-estimation (TDE) sliding-mode tracking law for a single-output plant.

Built from the same blocks as the seed-000 laws (:mod:`smcgen.laws.blocks`), for *any* plant whose
measured output ``y`` has relative degree ``order`` (1 or 2) with respect to the control ``u``.
The plant is written as the ultra-local model ``y^(order) = G(t) + chi u``, where ``chi`` is the
designer's nominal input gain and ``G`` lumps everything else (unknown dynamics, friction, load,
the error in chi).  Time-delay estimation takes ``G`` from one delay ``nu`` ago; with e = y_ref - y::

    G_hat(t) = y^(order)(t - nu) - chi u(t - nu)                              (TDE)
    s = e + lam int e dt                                                      (surface, order 1)
    s = de/dt + lam e                                                         (surface, order 2)
    u_eq = (dy_ref/dt - G_hat + lam e) / chi                                  (equivalent law, order 1)
    u_eq = (d2y_ref/dt2 - G_hat + lam de/dt) / chi                            (equivalent law, order 2)
    u_sw = kappa sw(s) / chi,  sw = sat(s / Delta) or sign(s)                 (switching law)
    u = u_eq + u_sw                                                           (control)

With ``G_tilde = G - G_hat`` the closed loop is ``ds/dt = -G_tilde - kappa sw(s)``, so with
``V = s^2 / 2``: ``dV/dt = -s G_tilde - kappa |s| <= -(kappa - G_tilde_max) |s|`` (outside the boundary
layer): ``kappa > G_tilde_max`` makes ``s = 0`` reached in finite time ``t_r <= |s(0)| / (kappa - G_tilde_max)``,
and on ``s = 0`` the error decays as ``exp(-lam t)``.  :meth:`TDESlidingMode.analysis` derives all of
this from the law's own step graph (:class:`TDESlidingModeAnalysis`): ``ds/dt`` with the law's ``u``
substituted into ``y^(order) = G + chi u``, the reaching margin from the worst case over
``|G_tilde| <= G_tilde_max``, the boundary layer's sampled stability from the derived ``ds/dt`` inside
it; and, when the law knows its plant (``smcgen`` gives it the case study's plant), the relative
degree of the output and the plant's actual input gain ``chi_plant = d y^(order) / d u`` from the
plant's graph (otherwise the assumption ``chi_plant``).

Structural options (fixed at construction): ``output`` (name of the plant output, the inputs are
``<output>``, ``<output>_ref``, ``<output>_ref_dot`` and, for order 2, ``<output>_ref_ddot``),
``order``, ``nu`` (TDE delay in seconds, a positive multiple of Ts; default one sample),
``tde_scheme``, ``switching`` (``"sat"`` or ``"sign"``), ``u_limits`` (actuator limits or None; with
limits the surface integral of order 1 is frozen while u is limited and it would drive u further
out, and the TDE remembers the applied control, docs/equations.md#sall-actuator-limits),
``control`` (name of the control output), ``unit`` (unit of ``y``) and ``discretisation``
(``"explicit"``, default: ``sw(s_k)``; ``"implicit"``: the backward-Euler value of the switching
function, ``sw = clip(s_k / (Ts kappa), -1, 1)`` for sign and ``clip(s_k / (Delta + Ts kappa), -1, 1)``
for sat: the one-step model ``s_(k+1) = s_k - Ts kappa sw`` is the derived ``ds/dt`` with ``G_tilde = 0``,
the equivalent control cancelling the rest, docs/equations.md#sall-implicit).

Gains (tunable, fields of the generated C parameter struct): ``chi``, ``lam``, ``kappa``, ``Delta``;
pass other defaults with ``gains={...}``.  Assumptions used only by the stability checks:
``chi_plant`` (the plant's actual input gain, default: chi) and ``G_tilde_max`` (bound on the TDE
error); state them with ``assume={...}`` or ``smcgen inspect --set``.

Example (a DC-motor position loop, see the README section "Adding your own plant")::

    TDESlidingMode(1e-3, name="dc_motor_smc", output="theta", order=2,
                   gains={"chi": 1500.0, "lam": 20.0, "kappa": 200.0, "Delta": 0.5},
                   assume={"chi_plant": 1250.0, "G_tilde_max": 50.0})
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import sympy as sp

from smcgen.core.analysis import (Analysis, Bound, Bounded, ContinuousModel, Reaching, StepGraph, cancel_by_value, combine,
                                  expr_text, implicit_layer, lumped_split, numeric, prove_form, reaching, remainder_assumption,
                                  sampled_sign_law)
from smcgen.core.decoupling import analyse_decoupling, declared_box
from smcgen.core.interval import evaluate as interval_evaluate
from smcgen.core.law import CheckResult, Evidence, Law, Option
from smcgen.core.params import Param, ParamSet, ParameterError, nonnegative, nonzero, positive
from smcgen.core.symbolic import Signal
from smcgen.core.util import c_identifier

from smcgen.laws.blocks.memory import AntiWindup, backward_difference, check_limits, integrate_aw
from smcgen.laws.blocks.switching import check_discretisation, switching_function
from smcgen.laws.blocks.tde import SCHEMES, delay_samples, tde_estimate, tde_terms

__all__ = ["TDESlidingMode", "TDESlidingModeAnalysis"]

REF = "Youcef-Toumi & Ito 1990 (TDE); Slotine & Li 1991 (sliding mode)"

PARAMS = ParamSet(
    [
        Param("chi", 1.0, unit="(y units)/s^order per u unit", doc="nominal input gain of y^(order) = G + chi u", symbol="chi", eq="ultra-local model", conditions=(nonzero(),), source="user"),
        Param("lam", 10.0, unit="1/s", doc="sliding-surface slope (error decay rate on s = 0)", symbol="lambda", eq="surface", conditions=(positive(),), source="user"),
        Param("kappa", 1.0, unit="(y units)/s^order", doc="switching gain", symbol="kappa", eq="reaching law", conditions=(positive(),), source="user"),
        Param("Delta", 0.01, unit="(s units)", doc="boundary-layer width of sat(s/Delta)", symbol="Delta", eq="switching", conditions=(positive(),), source="user"),
    ]
)

ASSUMPTIONS = ParamSet(
    [
        Param("chi_plant", 1.0, unit="(y units)/s^order per u unit", doc="actual input gain of the plant (assumed)", symbol="chi_p", eq="TDE error dynamics", conditions=(nonzero(),), source="user"),
        Param("G_tilde_max", 0.0, unit="(y units)/s^order", doc="bound on the TDE error |G - G_hat| (assumed)", symbol="G_tilde_max", eq="Lyapunov", conditions=(nonnegative(),), source="user"),
        Param("s0", 1.0, unit="(s units)", doc="bound on |s(0)| used in the reaching-time bound (assumed)", symbol="s(0)", eq="reaching time", conditions=(nonnegative(),), source="user"),
    ]
)


class TDESlidingMode(Law):
    """A TDE sliding-mode tracking law for one plant output of relative degree ``order`` (any plant).

    The time-delay estimate of the unknown dynamics, a linear sliding surface of the tracking error and
    a switching term (sign or boundary-layer saturation); the constructor's ``gains`` and ``assume`` set
    the parameter defaults and the assumed quantities of its conditions.
    """

    name = "tde_sliding_mode"
    title = "TDE sliding-mode tracking law"
    case = "user"
    source = "generic TDE + sliding mode (" + REF + ")"

    def __init__(self, Ts: float, name: str | None = None, title: str | None = None, gains: dict | None = None,
                 assume: dict | None = None, **options):
        super().__init__(Ts, name=name, title=title, **options)
        self.params = PARAMS.with_defaults(gains, self.title, "gain")
        assume = dict(assume or {})
        assume.setdefault("chi_plant", self.params["chi"].default)
        self.assumptions = ASSUMPTIONS.with_defaults(assume, self.title, "assumption")
        y, unit = self.options["output"], self.options["unit"]
        ins = [Signal(y, unit, "measured output"), Signal(f"{y}_ref", unit, "reference"),
               Signal(f"{y}_ref_dot", f"{unit}/s", "reference rate")]
        if self.options["order"] == 2:
            ins.append(Signal(f"{y}_ref_ddot", f"{unit}/s^2", "reference acceleration"))
        self.inputs = tuple(ins)
        self.outputs = (
            Signal(self.options["control"], "-", self._control_doc()),
            Signal("e", unit, "tracking error y_ref - y"),
            Signal("s", "-", "sliding variable"),
            Signal("G_hat", f"{unit}/s^{self.options['order']}", "TDE estimate of G"),
        )

    def variant(self, Ts: float | None = None, **options) -> "TDESlidingMode":
        """The same law (name, title, gains, assumptions, input ranges) with other structural options.

        Parameters
        ----------
        Ts : float, optional
            Sample time (default: this law's); ``nu`` follows it when it was one sample.
        **options
            Structural options that replace this law's (e.g. ``discretisation="implicit"``).
        """
        opts = dict(self.options)
        if Ts is not None and opts["nu"] == self.Ts and "nu" not in options:
            opts["nu"] = float(Ts)
        law = TDESlidingMode(self.Ts if Ts is None else float(Ts), name=self.name, title=self.title, gains=self.params.defaults(),
                             assume=self.assumptions.defaults(), input_ranges=self._range_overrides, **{**opts, **options})
        law.plant = self.plant
        return law

    def _control_doc(self) -> str:
        c, lim = self.options["control"], self.options["u_limits"]
        doc = f"control signal {c} = u_eq + u_sw"
        return doc + (f", limited to [{lim[0]:g}, {lim[1]:g}]" if lim is not None else "")

    option_docs = (
        Option("output", "name of the measured output y"),
        Option("order", "relative degree of y"),
        Option("nu", "TDE delay [s]"),
        Option("tde_scheme", "difference giving y^(order)(t - nu) (docs/equations.md#sall-tde)"),
        Option("switching", "switching function: sat (boundary layer Delta) or sign"),
        Option("u_limits", "control limits; none: not limited"),
        Option("control", "name of the control output"),
        Option("unit", "unit of y"),
        Option("discretisation", "explicit sw(s_k) or implicit (backward-Euler switching, docs/equations.md#sall-implicit)",
               applies=lambda o: o["discretisation"] != "explicit"),
    )

    @classmethod
    def default_options(cls):
        return {"output": "y", "order": 2, "nu": None, "tde_scheme": None, "switching": "sat", "u_limits": None,
                "control": "u", "unit": "-", "discretisation": "explicit"}

    def validate_options(self):
        o = self.options
        for k in ("output", "control"):
            if not isinstance(o[k], str) or c_identifier(o[k]) != o[k]:
                raise ParameterError(f"{self.title}: option {k} = {o[k]!r} violates {k} a C identifier; use {c_identifier(o[k])!r}")
        if o["control"] in ("e", "s", "G_hat"):
            raise ParameterError(f"{self.title}: option control = {o['control']!r} clashes with a diagnostic output (e, s, G_hat)")
        if o["order"] not in (1, 2):
            raise ParameterError(f"{self.title}: option order = {o['order']!r} violates order in (1, 2) (relative degree of y)")
        if o["nu"] is None:
            o["nu"] = self.Ts
        if not (isinstance(o["nu"], (int, float)) and math.isfinite(o["nu"]) and o["nu"] > 0):
            raise ParameterError(f"{self.title}: option nu = {o['nu']!r} violates nu > 0 (TDE delay)")
        self.delay = delay_samples(float(o["nu"]), self.Ts, self.title, "TDE")
        if o["tde_scheme"] is None:
            o["tde_scheme"] = SCHEMES[o["order"]][0]
        if o["tde_scheme"] not in SCHEMES[o["order"]]:
            raise ParameterError(f"{self.title}: option tde_scheme = {o['tde_scheme']!r} violates tde_scheme in {SCHEMES[o['order']]} for order {o['order']}")
        if o["switching"] not in ("sat", "sign"):
            raise ParameterError(f"{self.title}: option switching = {o['switching']!r} violates switching in ('sat', 'sign')")
        o["u_limits"] = check_limits(self.title, "u_limits", o["u_limits"])
        check_discretisation(self.title, o["discretisation"])

    def define(self, b):
        o, p = self.options, b.p
        y = o["output"]
        yk, r, r1 = b.inp[y], b.inp[f"{y}_ref"], b.inp[f"{y}_ref_dot"]
        e = b.tag("e", r - yk, eq="tracking error", doc="y_ref - y", role="error")
        est = tde_estimate(b, "tde", yk, p.chi, self.delay, order=o["order"], scheme=o["tde_scheme"])
        b.tag("G_hat", est.estimate, eq="TDE", doc="y^(order)(t - nu) - chi u(t - nu)", role="estimate")
        aw = AntiWindup(b, o["u_limits"])
        if o["order"] == 1:
            # the integral moves u through kappa sw(s) / chi (lam, kappa > 0): its push has the sign of e / chi
            s = e + p.lam * integrate_aw(b, "int_e", e, aw, 1.0 / p.chi)
            u_eq = (r1 - est.estimate + p.lam * e) / p.chi
        else:
            edot = b.tag("edot", r1 - backward_difference(b, "y", yk), eq="tracking error", doc="dy_ref/dt - (y(k) - y(k-1))/Ts",
                         role="error")
            s = edot + p.lam * e
            u_eq = (b.inp[f"{y}_ref_ddot"] - est.estimate + p.lam * edot) / p.chi
        b.tag("s", s, eq="surface", doc="sliding variable", role="sliding_variable")
        b.tag("u_eq", u_eq, eq="equivalent law", doc="equivalent control", role="equivalent_control")
        sw = switching_function(b, "sat_linear" if o["switching"] == "sat" else "sign", s, Delta=p.Delta,
                                discretisation=o["discretisation"], gain=p.kappa)
        u = u_eq + p.kappa * sw / p.chi
        b.tag("u", u, eq="u = u_eq + u_sw", doc="control before the actuator limits", role="control")
        aw.commit(u)
        if o["u_limits"] is not None:
            u = ca.fmin(ca.fmax(u, o["u_limits"][0]), o["u_limits"][1])
        est.commit(u)  # the TDE remembers the applied (limited) control
        b.output(o["control"], u)
        b.output("e", e)
        b.output("s", s)
        b.output("G_hat", est.estimate)

    # --- readable math and conditions --------------------------------------------------------
    def _symbols(self):
        t, nu = sp.symbols("t nu", nonnegative=True)
        R = {n: sp.Symbol(n, real=True) for n in ("e", "edot", "s", "u", "u_eq", "u_sw", "V", "Vdot", "G", "Ghat", "Gtilde",
                                                 "ydot_ref", "yddot_ref")}
        P = {n: sp.Symbol(n, positive=True) for n in ("lambda", "kappa", "Delta")}
        y, u = sp.Function("y"), sp.Function("u")
        return R | P | {"t": t, "nu": nu, "chi": sp.Symbol("chi", nonzero=True), "ie": sp.Integral(R["e"], t),
                        "ynu": sp.Derivative(y(t - nu), (t, self.options["order"])), "unu": u(t - nu)}

    def math(self):
        S = self._symbols()
        o = self.options
        if o["order"] == 1:
            surface = S["e"] + S["lambda"] * S["ie"]
            u_eq = (S["ydot_ref"] - S["Ghat"] + S["lambda"] * S["e"]) / S["chi"]
        else:
            surface = S["edot"] + S["lambda"] * S["e"]
            u_eq = (S["yddot_ref"] - S["Ghat"] + S["lambda"] * S["edot"]) / S["chi"]
        sw = sp.Function("sat")(S["s"] / S["Delta"]) if o["switching"] == "sat" else sp.sign(S["s"])
        if o["discretisation"] == "implicit":  # backward-Euler value of sw (docs/equations.md#sall-implicit)
            Ts = sp.Symbol("T_s", positive=True)
            sw = sp.Function("sat")(S["s"] / ((S["Delta"] if o["switching"] == "sat" else 0) + Ts * S["kappa"]))
        u_sw = S["kappa"] * sw / S["chi"]
        out = [
            ("sliding surface", sp.Eq(S["s"], surface), "surface"),
            ("time-delay estimate", sp.Eq(S["Ghat"], S["ynu"] - S["chi"] * S["unu"]), f"TDE, nu = {o['nu']:g} s"),
            ("equivalent law", sp.Eq(S["u_eq"], u_eq), "ds/dt = 0 with G = G_hat"),
            ("switching law", sp.Eq(S["u_sw"], u_sw), "reaching law"),
        ]
        u = S["u_eq"] + S["u_sw"]
        if o["u_limits"] is not None:
            lo, hi = o["u_limits"]
            u = sp.Min(sp.Max(u, sp.Float(lo, 6)), sp.Float(hi, 6))
        out.append(("control", sp.Eq(S["u"], u), f"u = u_eq + u_sw, the output {o['control']}"))
        out.append(("Lyapunov function", sp.Eq(S["V"], S["s"] ** 2 / 2), "Lyapunov"))
        out.append(("Lyapunov derivative", sp.Eq(S["Vdot"], self.lyapunov_derivative()), "dV/dt along ds/dt = -G_tilde - kappa sw(s)"))
        return out

    def lyapunov_derivative(self):
        """dV/dt with V = s^2/2 along the derived closed loop, outside the boundary layer (SymPy)."""
        return self.analysis().derived["Vdot_out"]

    def analysis(self):
        return TDESlidingModeAnalysis(self, self.plant)


def _layer(options, Delta, kappa, Ts):
    """Width of the layer where ``sw`` is not ``sign(s)``: ``Delta`` (sat), 0 (sign); implicit: ``+ Ts kappa``."""
    base = Delta if options["switching"] == "sat" else sp.Integer(0)
    return base + Ts * kappa if options["discretisation"] == "implicit" else base


class TDESlidingModeAnalysis(Analysis):
    """The derived analysis of :class:`TDESlidingMode` (see the module docstring)."""

    def derive(self, g: StepGraph) -> dict:
        law = self.law
        o = law.options
        y = o["output"]
        order = o["order"]
        cm = ContinuousModel(g, keep=["G_hat", "s", "sw"])
        ys, r, r1 = g.sym(y), g.sym(f"{y}_ref"), g.sym(f"{y}_ref_dot")
        y1 = sp.Symbol(f"{y}_dot", real=True)
        _G, Gt, Gh, chi = sp.Symbol("G", real=True), sp.Symbol("G_tilde", real=True), g.tag_symbol("G_hat"), g.sym("chi")
        cm.rate(r, r1)
        cm.rate(ys, y1)
        if order == 2:
            r2 = g.sym(f"{y}_ref_ddot")
            y2 = sp.Symbol(f"{y}_ddot", real=True)
            cm.rate(r1, r2)
            cm.rate(y1, y2)
            cm.backward_difference("edot", y, "y_prev", reference=r1, derivative=y1)
            top = y2
        else:
            cm.integrator("int_e", r - ys, "int e: int_e(k) = int_e(k-1) + Ts e")
            top = y1
        deriv, u_del = tde_terms(g, "tde", ys, law.delay, order, o["tde_scheme"])
        cm.evidence.append(prove_form(g, "G_hat = y^(order)(t - nu) - chi u(t - nu) (TDE, after start-up)", "G_hat",
                                      deriv - chi * u_del, subs=cm.steady))
        s_expr = cm.sympy("s")
        lam = g.sym("lam")
        e = r - ys
        want = (r1 - y1) + lam * e if order == 2 else e + lam * cm.extra[-1][1]
        ok = sp.expand(s_expr - want) == 0
        cm.evidence.append(Evidence("s = de/dt + lam e" if order == 2 else "s = e + lam int e", ok, "symbolic",
                                    differs="" if ok else f"s = {sp.sstr(s_expr)}"))
        sdot, missing = cm.derivative(s_expr)
        u = cm.sympy("u")
        sdot = sp.expand(sdot.subs(top, Gt + Gh + chi * u))
        sdot = cancel_by_value(cm, sdot, ["G_hat"])  # G_hat used in an equal, rebuilt form cancels by value
        s = g.tag_symbol("s")
        sw = g.tag_symbol("sw")
        sw_val = g.sympy("sw", keep=["s"])
        Delta, _kappa = g.sym("Delta"), g.sym("kappa")
        layer = _layer(o, Delta, _kappa, law.Ts)
        if o["discretisation"] == "implicit":  # the layer's width read off the graph: 1 / (slope of sw inside it)
            layer = implicit_layer(sw_val, s, layer)
        tpos = sp.Symbol("t_s", positive=True)
        ok_out = all(sp.simplify(sw_val.subs(s, side * (layer + tpos)) - side) == 0 for side in (1, -1))
        ev_sw = Evidence(f"sw(s) = sign(s) for |s| > {layer}", ok_out, "symbolic",
                         differs="" if ok_out else f"sw(s) = {sp.sstr(sw_val)}")
        sdot_full = sp.expand(sdot.subs(sw, sw_val))
        sdot_out = sp.expand(sdot.subs(sw, sp.sign(s)))
        Gmax = sp.Symbol("G_tilde_max", nonnegative=True)
        params = [g.sym(n) for n in law.params.names]
        # implicit: outside its layer sw = sign(s) (ev_sw proves it on the graph), so the margin is taken on that form
        red = reaching(sdot_out if o["discretisation"] == "implicit" else sdot_full, s, [Bounded(Gt, Gmax)], layer,
                       allowed=params + [Gmax])
        inside = None
        if o["switching"] == "sat" or o["discretisation"] == "implicit":
            q = sp.Symbol("q_s", positive=True)
            sd_in = sp.simplify(sdot_full.subs(s, layer / (1 + q)))  # 0 < s < layer
            sd_in = sp.expand(sd_in.subs(q, layer / s - 1))
            inside = sp.simplify(sp.diff(sd_in, s))
        # decay rate of e on s = 0: s = c1 de/dt + c0 e (order 2) or s = c1 e + c0 int e (order 1) -> rate c0 / c1
        if order == 2:
            rate = sp.simplify(sp.diff(s_expr, r) / sp.diff(s_expr, r1))
        else:
            rate = sp.simplify(sp.diff(s_expr, cm.extra[-1][1]) / sp.diff(s_expr, r))
        split = lumped_split(sdot_out, s, {"G_hat": Gh}, [Bounded(Gt, Gmax)], params + [Gmax])
        return {"split": split, "sdot": sdot_full, "sdot_out": sdot_out, "surface_rate": rate, "Vdot_out": sp.expand(s * sdot_out).subs(s * sp.sign(s), sp.Abs(s)),
                "missing": missing, "evidence": cm.evidence, "ev_sw": ev_sw, "red": red, "Gmax": Gmax, "Gt": Gt, "s": s,
                "inside_slope": inside, "plant": self._plant_facts(), "layer": layer}

    def _plant_facts(self):
        plant = self.plant
        if plant is None:
            return None
        law = self.law
        y = law.options["output"]
        names_y = [s.name for s in plant.outputs]
        names_u = [s.name for s in plant.inputs]
        if y not in names_y or law.options["control"] not in names_u:
            return None
        res = analyse_decoupling(plant)
        iy, iu = names_y.index(y), names_u.index(law.options["control"])
        Dm = res.decoupling_matrix
        if Dm is None:
            return {"order": res.relative_degrees[iy], "chi": None, "plant": plant.name, "expr": None}
        ex = Dm[iy, iu]
        vals = plant.params.defaults()
        sub = {t: vals[t.name] for t in res.symbols["theta"]}
        sub.update(dict(zip(res.symbols["x"], plant.x0)))
        sub.update(dict(zip(res.symbols["d"], plant.d_nominal)))
        sub.update({uu: 0 for uu in res.symbols["u"]})
        return {"order": res.relative_degrees[iy], "chi": float(sp.sympify(ex).subs(sub)), "expr": sp.simplify(ex),
                "plant": plant.name, "range": self._gain_range(plant, iy, iu, res.relative_degrees[iy])}

    def _gain_range(self, plant, iy: int, iu: int, order):
        """The plant's input gain d y^(order)/d u over its declared ranges (docs/equations.md#sall-analysis-round-two).

        The box: each state, input and disturbance over its declared ``range`` (a state without one
        over the declared range of an output that is that state,
        :func:`smcgen.core.decoupling.declared_box`; a signal without one
        at x0, the nominal disturbance, and the control within the law's ``u_limits`` or at 0), the
        parameters at their defaults.  The gain is enclosed by interval arithmetic on its CasADi
        graph (:func:`smcgen.core.interval.evaluate`); 1000 random points and the box's corners give
        the worst point.  ``local`` is True when no range is declared (the box is one point).
        """
        if order is None:
            return None
        x, u = ca.SX.sym("x", plant.nx), ca.SX.sym("u", plant.nu)
        dd, th = ca.SX.sym("d", plant.nd), ca.SX.sym("th", len(plant.params))
        phi = plant.h(x, th)[iy]
        xdot = plant.f(x, u, dd, th)
        for _ in range(int(order)):
            phi = ca.mtimes(ca.jacobian(phi, x), xdot)
        gain = ca.jacobian(phi, u)[iu]
        names, lo, hi = [], [], []
        declared = declared_box(plant)  # a state without a range of its own: the declared range of its output

        def add(signals, point, prefix):
            k = 0
            for sg in signals:
                for j in range(sg.size):
                    rng = getattr(sg, "range", None)
                    if rng is None and prefix == "x" and sg.size == 1 and sg.name in declared:
                        rng = declared[sg.name][0]
                    a, b = (float(rng[0]), float(rng[1])) if rng is not None else (float(point[k]), float(point[k]))
                    names.append(sg.name if sg.size == 1 else f"{sg.name}[{j}]")
                    lo.append(a)
                    hi.append(b)
                    k += 1

        add(plant.states, list(plant.x0), "x")
        lim = self.law.options.get("u_limits")
        upoint = [0.0] * plant.nu
        add(plant.inputs, upoint, "u")
        if lim is not None and lo[plant.nx + iu] == hi[plant.nx + iu]:
            lo[plant.nx + iu], hi[plant.nx + iu] = float(lim[0]), float(lim[1])
        add(plant.disturbances, list(plant.d_nominal), "d")
        defaults = plant.params.defaults()
        for nm in plant.params.names:
            names.append(nm)
            lo.append(float(defaults[nm]))
            hi.append(float(defaults[nm]))
        v = ca.vertcat(x, u, dd, th)
        f = ca.Function("gain", [v], [gain])
        glo, ghi = interval_evaluate(f, np.array([lo]), np.array([hi]))
        lo_a, hi_a = np.array(lo), np.array(hi)
        span = hi_a - lo_a
        finite = np.isfinite(span)
        rng = np.random.default_rng(3)
        pts = lo_a + np.where(finite, span, 0.0) * rng.uniform(size=(1000, len(lo)))
        vals = np.array(f.map(pts.shape[0])(pts.T), dtype=float).ravel()
        local = bool(np.all(span == 0))
        return {"lo": float(glo[0, 0]), "hi": float(ghi[0, 0]), "points": pts, "values": vals, "names": names, "local": local,
                "box": [(n_, a, b) for n_, a, b in zip(names, lo, hi) if a != b]}

    def conditions(self, values, assumptions=None):
        law = self.law
        a = law.assumptions.resolve(f"{law.title} assumptions", assumptions)
        d = self.derived
        chi, lam, kappa, _Delta = values["chi"], values["lam"], values["kappa"], values["Delta"]
        gmax = a["G_tilde_max"]
        Ts = law.Ts
        loop_ev = [combine("closed-loop sliding dynamics from the law graph", d["evidence"])]
        if d["missing"]:
            loop_ev.append(Evidence("ds/dt complete", False, differs=f"no rate for {', '.join(map(str, d['missing']))}"))
        out = []
        pf = d["plant"]
        if pf is not None:
            ok = pf["order"] == law.options["order"]
            out.append(CheckResult(
                "relative_degree", f"relative degree of {law.options['output']} in {law.options['control']} = order = {law.options['order']}",
                "ultra-local model", ok, value=float(pf["order"] or 0), bound=float(law.options["order"]),
                detail=f"derived from the plant {pf['plant']}", origin="derived", origin_detail=f"plant model {pf['plant']}",
                evidence=[Evidence("relative degree of the plant output", ok, "symbolic",
                                   differs="" if ok else f"the plant's relative degree is {pf['order']}")]))
        where = ""
        if pf is not None and pf["chi"] is not None:
            chi_p = pf["chi"]
            gr = pf.get("range")
            origin, od = "derived", (f"plant model {pf['plant']}: chi_plant = d y^(order)/d u = {sp.sstr(pf['expr'])}"
                                     + (f" (the stated assumption chi_plant = {a['chi_plant']:.6g}"
                                        + (" agrees at the nominal point)" if abs(a["chi_plant"] - chi_p) <= 1e-9 * abs(chi_p)
                                           else " differs; the plant's value is used)")))
            if gr is not None and not gr["local"]:
                ends = [gr["lo"], gr["hi"]]
                ratio = max(abs(1.0 - g / chi) if math.isfinite(g) else math.inf for g in ends)
                j = int(np.argmax(np.abs(1.0 - gr["values"] / chi)))
                ranged = {n for n, _, _ in gr["box"]}
                pt = ", ".join(f"{n} = {v:.4g}" for n, v in zip(gr["names"], gr["points"][j]) if n in ranged)
                where = (f"; over the plant's declared ranges ({', '.join(f'{n} in [{a_:g}, {b_:g}]' for n, a_, b_ in gr['box'])}) "
                         f"chi_plant in [{gr['lo']:.6g}, {gr['hi']:.6g}] (interval arithmetic); worst sampled point {pt}: "
                         f"chi_plant = {gr['values'][j]:.6g}")
                od += "; bounded over the plant's declared ranges (smcgen.core.interval)"
            else:
                ratio = abs(1.0 - chi_p / chi)
                where = "; at the plant's nominal point only (x0, nominal disturbance, u = 0: the plant declares no ranges; a local condition)"
        else:
            chi_p, origin, od = a["chi_plant"], "assumption", "chi_plant stated by the user (no plant model given)"
            ratio = abs(1.0 - chi_p / chi)
        out.append(CheckResult("tde_contraction", "|1 - chi_plant/chi| < 1 (TDE error contracts)", "TDE error dynamics",
                               ratio < 1.0, value=ratio, bound=1.0,
                               detail=f"chi_plant = {chi_p:.6g}, chi = {chi:.6g}: 0 < chi_plant/chi < 2 is needed{where}",
                               latex=r"\left|1-\chi_p/\chi\right| < 1", origin=origin, origin_detail=od,
                               assumed={} if origin == "derived" else {"chi_plant": chi_p},
                               evidence=loop_ev[:1]))
        out.append(CheckResult("closed_loop_surface", f"ds/dt = {sp.sstr(d['sdot'])} (law substituted, derived)", "surface dynamics",
                               not d["missing"], detail="u of the law substituted into y^(order) = G + chi u, G = G_tilde + G_hat",
                               latex=r"\dot s = -\tilde G - \kappa\,\mathrm{sw}(s)", origin="derived",
                               origin_detail="law graph + ultra-local model", evidence=loop_ev))
        red = d["red"]
        rev = loop_ev + [d["ev_sw"], red.evidence]
        if red.eta is not None:
            thr = sp.solve(sp.Eq(red.eta, 0), d["Gmax"])
            bound = numeric(thr[0], values) if thr else None
            stmt = f"G_tilde_max < {sp.sstr(thr[0]).replace('/', ' / ') if thr else '?'} (dV/dt <= -({expr_text(red.eta)})|s| < 0)"
        else:
            bound, stmt = None, "G_tilde_max < (does not apply)"
        out.append(CheckResult("reaching", stmt, "Lyapunov", bound is not None and gmax < bound, value=gmax, bound=bound,
                               detail=f"V = s^2/2, dV/dt = {sp.sstr(d['Vdot_out'])} outside the boundary layer"
                               + ("" if red.eta is not None else f"; {red.evidence.differs}") + "; lumped term G = G_hat + G_tilde: "
                               + d["split"]["text"],
                               latex=r"\tilde G_{\max} < \kappa", origin="derived",
                               origin_detail="worst case of the derived s ds/dt over |G_tilde| <= G_tilde_max",
                               assumed={"G_tilde_max": gmax, **remainder_assumption(d["split"])},
                               checked_along="smcgen run: the trajectory table of the case study", evidence=rev))
        eta = numeric(red.eta, {**values, "G_tilde_max": gmax}) if red.eta is not None else -1.0
        tr = a["s0"] / eta if eta > 0 else math.inf
        out.append(CheckResult("reaching_time", "t_r <= |s(0)| / eta (eta the derived margin)", "reaching time", eta > 0, value=tr,
                               detail=f"|s(0)| = {a['s0']:.6g}, eta = {eta:.6g}: t_r <= {tr:.6g} s",
                               latex=r"t_r \le |s(0)|/(\kappa-\tilde G_{\max})", required=False, origin="derived",
                               origin_detail="from the derived margin", assumed={"s0": a["s0"]}, evidence=rev))
        implicit = law.options["discretisation"] == "implicit"
        if implicit:
            # outside the layer |s| decreases by at least Ts eta per sample (the derived margin); inside the sign layer
            # (the derived slope -1/Ts) one sample maps s to -Ts G_tilde: finite-step reaching of the residual band
            width = numeric(d["layer"], values)
            steps = math.floor(max(a["s0"] - width, 0.0) / (Ts * eta)) + 2 if eta > 0 else math.inf
            out.append(CheckResult("finite_step_reaching", "k_r <= floor((|s(0)| - layer) / (Ts eta)) + 2 samples to the band",
                                   "implicit reaching", eta > 0, value=float(steps),
                                   detail=f"|s(0)| = {a['s0']:.6g}, layer {width:.6g}, Ts eta = {Ts * eta:.6g}",
                                   required=False, origin="derived",
                                   origin_detail="the derived margin outside the implicit layer and its derived width",
                                   assumed={"s0": a["s0"], "G_tilde_max": gmax}, evidence=rev))
        if law.options["switching"] == "sat" or implicit:
            c = d["inside_slope"]
            linear = c is not None and all(x.name in values for x in c.free_symbols)
            cv = numeric(c, values) if linear else math.nan
            q = -cv * Ts
            lin_ev = Evidence("ds/dt is linear in s inside the boundary layer (sat(s/Delta) = s/Delta)", linear, "symbolic",
                              differs="" if linear else f"d(ds/dt)/ds = {sp.sstr(c)}")
            out.append(CheckResult("discrete_boundary_layer",
                                   "-Ts d(ds/dt)/ds < 2 inside the implicit layer (sampled implicit switching is stable)" if implicit
                                   else "kappa Ts / Delta < 2 (sampled sat(s/Delta) is stable)",
                                   "sampled boundary layer", 0 < q < 2.0, value=q, bound=2.0, evidence=loop_ev + [lin_ev],
                                   detail=(f"inside |s| < Delta the derived ds/dt has slope d(ds/dt)/ds = {sp.sstr(c)}: "
                                           f"s_(k+1) = (1 + Ts ({cv:.6g})) s_k - Ts G_tilde, Ts = {Ts:g} s"),
                                   latex=r"\kappa T_s/(\Delta + \kappa T_s) < 2" if implicit else r"\kappa T_s/\Delta < 2", origin="derived",
                                   origin_detail="the derived ds/dt inside the boundary layer, "
                                   + ("the implicit layer of width Delta + Ts kappa (sign: Ts kappa)" if implicit else "explicit Euler at Ts")))
            sb = gmax / (-cv) if linear and cv < 0 else math.inf
            eb = sb / lam if law.options["order"] == 2 else 2 * sb
            out.append(CheckResult("ultimate_bound", "|s| <= G_tilde_max / |d(ds/dt)/ds| inside the layer, |e| bounded accordingly",
                                   "boundary layer", math.isfinite(eb), value=eb,
                                   detail=f"informational (not required): |s| <= {sb:.6g}, |e| <= {eb:.6g} (steady state)",
                                   latex=r"|s|\le\Delta\tilde G_{\max}/\kappa", required=False, origin="derived",
                                   origin_detail="the derived ds/dt inside the boundary layer", assumed={"G_tilde_max": gmax},
                                   evidence=loop_ev + [lin_ev]))
        else:
            band = (kappa + gmax) * Ts
            out.append(CheckResult("chattering_band", "|s| band ~ (kappa + G_tilde_max) Ts with sign switching", "sampled sign",
                                   math.isfinite(band), value=band,
                                   detail=f"informational (not required): band ~ {band:.6g}; use switching='sat' to remove chattering",
                                   required=False, origin="derived", origin_detail="the derived ds/dt with sign(s), one sample",
                                   assumed={"G_tilde_max": gmax}, evidence=rev))
        rate = numeric(d["surface_rate"], values)
        out.append(CheckResult("surface_resolution", f"{sp.sstr(d['surface_rate'])} Ts < 1 (the surface's decay is resolved at Ts)",
                               "sampling", rate * Ts < 1.0, value=rate * Ts, bound=1.0, latex=r"\lambda T_s < 1", required=False,
                               origin="derived", origin_detail=f"on s = 0 the derived surface gives de/dt = -({sp.sstr(d['surface_rate'])}) e",
                               evidence=loop_ev[:1]))
        return out

    def reaching(self, values, assumptions=None):
        a = self.law.assumptions.resolve(f"{self.law.title} assumptions", assumptions)
        red = self.derived["red"]
        if red.eta is None:
            return None
        eta = numeric(red.eta, {**values, "G_tilde_max": a["G_tilde_max"]})
        layer = numeric(self.derived["layer"], values) if self.law.options["discretisation"] == "implicit" else (
            float(_layer(self.law.options, values["Delta"], values["kappa"], self.law.Ts)))
        return Reaching(["s"], [eta], [layer], "s ds/dt <= -eta |s|")

    def sampled(self, values, assumptions=None):
        """The sampled law of s (docs/equations.md#sall-sampled-law): Euler of the ultra-local model, u held over Ts."""
        a = self.law.assumptions.resolve(f"{self.law.title} assumptions", assumptions)
        d = self.derived
        o = self.law.options
        gmax = a["G_tilde_max"]
        s_max = max(abs(a["s0"]), 1.0)
        return [sampled_sign_law("s", d["sdot"], d["s"], [Bounded(d["Gt"], d["Gmax"])], {**values, "G_tilde_max": gmax},
                                 self.law.Ts, s_max,
                                 f"explicit Euler of the ultra-local model y^({o['order']}) = G + chi u with u held over Ts "
                                 f"(the derived ds/dt), |G_tilde| <= G_tilde_max = {gmax:g}, |s| up to max(|s(0)|, 1)",
                                 band_limit=values["Delta"] if o["switching"] == "sat" else None)]

    def bounds(self, values, assumptions=None):
        a = self.law.assumptions.resolve(f"{self.law.title} assumptions", assumptions)
        kappa, Delta, Ts, sat = values["kappa"], values["Delta"], self.law.Ts, self.law.options["switching"] == "sat"

        implicit = self.law.options["discretisation"] == "implicit"

        def gt(run, law, v):
            sv = run["s"]
            if implicit:
                sw = np.clip(sv / float(_layer(self.law.options, Delta, kappa, Ts)), -1.0, 1.0)
            else:
                sw = np.clip(sv / Delta, -1.0, 1.0) if sat else np.sign(sv)
            return -(np.diff(sv) / Ts + kappa * sw[:-1])

        return [Bound("G_tilde = -(ds/dt + kappa sw(s))", a["G_tilde_max"], "-", gt, used_by="reaching (G_tilde_max)")]
