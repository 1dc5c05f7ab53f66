"""Signals, parameters and pieces shared by the FOMR laws of seed 002.

Every law tracks X = (beta, gamma) to X_r = (beta_r, gamma_r) with e = X - X_r (Eq. 17) on a design
model, by default the single-track model of Eq. (8) (:class:`~smcgen.models.fomr_single_track.FOMRSingleTrack`;
another plant with the outputs beta, gamma is passed as ``plant=``).  The nominal model parameters
(for Eq. 8: m, I_z, l_f, l_r, c_f, c_r, v_x, k) are tunable parameters of the law (C struct fields)
with the design model's defaults.

The inverse system of Eq. (15) is *derived from the design model's graph*
(:func:`smcgen.core.decoupling.inverse_terms`): ``y^(alpha) = b(X) + D U`` with ``D`` the decoupling
matrix and ``b`` the response at ``U = 0``; the law applies ``D^-1`` (option ``inverse="exact"``, the
default) or the inverse of D's diagonal (``"diagonal"``, the form the print suggests).  Changing
the design model (an equation or a parameter) changes the law's step and its C.
Sample time 1 ms (simulation; the paper's hardware loop took 21-23 ms of computation, Table 3).
"""
from __future__ import annotations

import dataclasses

import casadi as ca

from smcgen.core.decoupling import inverse_terms
from smcgen.core.law import Law, Option
from smcgen.core.params import Param, ParameterError, ParamSet, Relation, odd_positive_integer, positive
from smcgen.core.symbolic import Signal, sig
from smcgen.laws.blocks.memory import sample_index
from smcgen.models.fomr_single_track import BETA, GAMMA, INVERTIBLE, FOMRSingleTrack

__all__ = ["INPUTS", "nominal_params", "check_inverse", "signals", "terminal_surface", "design_theta", "model",
           "FOMRLaw", "InverseSystemDemo"]

TS = 1e-3

# Input ranges (not from paper): the measurements' are the plant outputs'; a step outside them is rejected.
INPUTS = (
    dataclasses.replace(BETA, doc="measured sideslip angle"),
    dataclasses.replace(GAMMA, doc="measured yaw rate"),
    Signal("beta_r", "rad", "sideslip reference", range=BETA.range, range_reason="the range of beta"),
    Signal("gamma_r", "rad/s", "yaw-rate reference", range=GAMMA.range, range_reason="the range of gamma"),
    Signal("beta_r_dot", "rad/s", "sideslip reference rate", range=(-1e3, 1e3),
           range_reason="the whole range of beta in 6 ms (6 samples at Ts = 1 ms)"),
    Signal("gamma_r_dot", "rad/s^2", "yaw-rate reference rate", range=(-1e4, 1e4),
           range_reason="the whole range of gamma in 4 ms"),
)

CONTROLS = (Signal("delta_f", "rad", "front steer angle"), Signal("M_z", "N m", "direct yaw moment"))
DIAG = (
    Signal("e_beta", "rad", "sideslip error e1 = beta - beta_r"),
    Signal("e_gamma", "rad/s", "yaw-rate error e2 = gamma - gamma_r"),
    Signal("s1", "rad", "sliding variable, channel 1 (Eq. 17)"),
    Signal("s2", "rad/s", "sliding variable, channel 2 (Eq. 17)"),
)

SURFACE_PARAMS = [
    Param("lam1", 2.0, unit="-", doc="surface gain lambda (channel 1)", symbol="lambda_11", eq="Eq. 17, Sec. V.A", conditions=(positive(),)),
    Param("lam2", 1.0, unit="-", doc="surface gain lambda (channel 2)", symbol="lambda_22", eq="Eq. 17, Sec. V.A", conditions=(positive(),)),
    Param("eta1", 5.0, unit="-", doc="terminal exponent numerator", symbol="eta1", eq="Eq. 17, Sec. V.A", conditions=(odd_positive_integer(),)),
    Param("eta2", 3.0, unit="-", doc="terminal exponent denominator", symbol="eta2", eq="Eq. 17, Sec. V.A", conditions=(odd_positive_integer(),)),
]
ETA_RATIO = Relation("1 < eta1/eta2 < 2", ("eta1", "eta2"), lambda a, b: 1.0 < a / b < 2.0, "Eq. 17")



def nominal_params(plant) -> list[Param]:
    """The design model's parameters as law parameters (its defaults, 'nominal model: ...').

    ``tunable=False``: the nominal model describes the robot; ``smcgen tune`` tunes the gains, not the vehicle.
    """
    return [Param(p.name, p.default, unit=p.unit, doc="nominal model: " + p.doc, symbol=p.symbol, eq=p.eq, conditions=p.conditions, source=p.source, tunable=False)
            for p in plant.params]


MODEL = nominal_params(FOMRSingleTrack())


INVERSE = Option("inverse", "inverse system of Eq. (15): exact (D^-1 of the derived decoupling matrix) or diagonal "
                 "(docs/equations.md#s002-inverse)")


def check_inverse(law: Law):
    """Refuse an ``inverse`` option other than ``exact`` or ``diagonal`` (Eq. 15)."""
    if law.options.get("inverse") not in ("exact", "diagonal"):
        raise ParameterError(f"{law.title}: option inverse = {law.options.get('inverse')!r} violates inverse in ('exact', 'diagonal') (Eq. 15)")


def signals(b):
    """X, X_r, dX_r/dt, e (2 x 1 each)."""
    i = b.inp
    X = ca.vertcat(i.beta, i.gamma)
    Xr = ca.vertcat(i.beta_r, i.gamma_r)
    Xrd = ca.vertcat(i.beta_r_dot, i.gamma_r_dot)
    return X, Xr, Xrd, X - Xr


def terminal_surface(b, e):
    """lambda sig(e)^(eta1/eta2) and Xi = I + lambda (eta1/eta2) diag(|e|^(eta1/eta2 - 1)) (Eqs. 17, 19)."""
    p = b.p
    r = p.eta1 / p.eta2
    lam = [p.lam1, p.lam2]
    term = ca.vertcat(*[lam[i] * sig(e[i], r) for i in range(2)])
    xi = [1.0 + lam[i] * r * ca.fabs(e[i]) ** (r - 1.0) for i in range(2)]
    return term, xi


def design_theta(b, plant):
    """The design model's parameter vector: the law's parameter of the same name, else the model's default."""
    defaults = plant.params.defaults()
    names = set(b.law.params.names)
    return ca.vertcat(*[b.p[n] if n in names else ca.SX(float(defaults[n])) for n in plant.params.names])


def model(b, law, inverse="exact"):
    """``(b(X), D^-1)`` of the law's design model (Eq. 15) from :func:`smcgen.core.decoupling.inverse_terms`;
    tags ``b_X`` and ``D_inv``."""
    plant = law.plant
    try:
        x = ca.vertcat(*[b.inp[s.name] for s in plant.states])
    except KeyError:
        raise ParameterError(f"{law.title}: design model {plant.name} has states {[s.name for s in plant.states]}; "
                             f"the law measures {[s.name for s in law.inputs]} (Eq. 15 needs the state)") from None
    t = inverse_terms(plant, x, ca.DM(list(plant.d_nominal)), design_theta(b, plant), inverse)
    if not t.affine:
        raise ParameterError(f"{law.title}: design model {plant.name} is not affine in the input; the inverse system of "
                             "Eq. (15) needs y^(alpha) = b(x) + D(x) u")
    bx = b.tag("b_X", t.b, eq="Eq. 15", doc="response of the design model at U = 0", role="intermediate")
    Dinv = b.tag("D_inv", t.Dinv, eq="Eq. 13, 15", doc=f"inverse of the decoupling matrix ({inverse})", role="intermediate")
    return bx, Dinv


class FOMRLaw(Law):
    """Common outputs/inputs and the design model; subclasses write ``define`` and ``own_params``.

    ``plant``: the design model (default :class:`~smcgen.models.fomr_single_track.FOMRSingleTrack`);
    the law's parameters are its nominal parameters followed by ``own_params``.
    """

    case = "fomr"
    inputs = INPUTS
    n_control = 2
    tracking_errors = ("e_beta", "e_gamma")
    option_docs = (INVERSE,)
    own_params: list = []
    relations: list = []
    retuned: dict = {}  # {name: default} replacing own defaults (a re-tuned parameter set)
    retune_note = "re-tuned"

    def __init__(self, Ts: float, plant=None, **options):
        self.plant = plant if plant is not None else FOMRSingleTrack()
        super().__init__(Ts, **options)
        out = []
        for p in nominal_params(self.plant) + list(self.own_params):
            if p.name in self.retuned:
                p = Param(p.name, self.retuned[p.name], unit=p.unit, doc=f"{p.doc} ({self.retune_note}; paper {p.default:g})", symbol=p.symbol, eq=p.eq, conditions=p.conditions, source="re-tuned, not from paper", tunable=p.tunable)
            out.append(p)
        names = {p.name for p in out}
        self.params = ParamSet(out, [r for r in self.relations if set(r.names) <= names])


class InverseSystemDemo(FOMRLaw):
    """Fig. 7 decoupling demonstration: the inverse system (15) driven by a linear outer loop.

    ``v = dX_r/dt - K_v (X - X_r)`` is the commanded y^(alpha) = dX/dt of the pseudo-linear composite
    system (16); ``u = B^-1 (v - A X)`` with the exact inverse ("with the inverse system") or
    ``u_i = (v_i - (A X)_i) / b_ii`` ("without": each input assigned to its own output, the coupling
    b21 ignored).  K_v = 20 1/s per channel (not from paper).
    """

    name = "fomr_inverse_demo"
    title = "inverse-system decoupling demonstration"
    source = "seed 002, Eqs. (15)-(16), Fig. 7"
    outputs = CONTROLS
    own_params = [
        Param("K_v1", 20.0, unit="1/s", doc="outer-loop gain, channel 1", symbol="K_v", eq="Fig. 7 demo", conditions=(positive(),), source="not from paper"),
        Param("K_v2", 20.0, unit="1/s", doc="outer-loop gain, channel 2", symbol="K_v", eq="Fig. 7 demo", conditions=(positive(),), source="not from paper"),
    ]
    relations = [INVERTIBLE]

    @classmethod
    def default_options(cls):
        return {"inverse": "exact"}

    def validate_options(self):
        check_inverse(self)

    def define(self, b):
        sample_index(b)
        X, Xr, Xrd, e = signals(b)
        bX, Dinv = model(b, self, self.options["inverse"])
        v = Xrd - ca.vertcat(b.p.K_v1 * e[0], b.p.K_v2 * e[1])
        U = ca.mtimes(Dinv, v - bX)
        b.output("delta_f", U[0])
        b.output("M_z", U[1])

