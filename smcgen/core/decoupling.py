"""Inverse-system decoupling analysis of any plant, symbolic (docs/equations.md, inverse system).

For ``xdot = f(x, u, d, theta)``, ``y = h(x, theta)`` (n states, j inputs, g outputs):

1. *Relative-degree vector* (Eq. 12): for each output y_i the Lie derivatives
   ``phi_0 = h_i``, ``phi_(k+1) = (d phi_k / dx) f`` are formed with ``casadi.jacobian`` until the
   input appears; alpha_i is the first k with ``d phi_k / du != 0``.  The disturbance d is held
   constant while differentiating (d-dot = 0: the decoupling is designed on the nominal model).
   An output whose derivatives up to order n never depend on u has no relative degree.
2. *Decoupling matrix* (Eq. 13): ``D(x, u, theta) = d y^(alpha) / d u^T`` (g x j), converted to SymPy
   (exactly the operations of the CasADi graph, walked instruction by instruction).
3. *Rank*: D is full row rank g as a matrix of functions iff a g x g minor is not identically zero.
   The determinant (square case) is factored in SymPy; "not identically zero" is proved by an
   exact evaluation at the plant's nominal point (x0, u = 0, d nominal, default parameters), where
   one non-zero value suffices, and the factors give the singular set (e.g. ``c_f - c_r k = 0``).
   ``det D == 0`` identically (SymPy simplifies it to 0) means *not decouplable*.
4. *Existence* (Eq. 13): full rank and ``sum alpha_i <= n``; ``sum alpha_i = n`` means no internal
   (zero) dynamics.
5. *Inverse map* ``u = psi(x, y^(alpha))`` (Eq. 15): when y^(alpha) is affine in u
   (``y^(alpha) = b(x) + D(x) u``, D independent of u) and D is square,
   ``psi = D^-1 (v - b(x))`` with v the commanded y^(alpha); otherwise psi is given implicitly
   (``phi(x, u) = v`` solved for u, unique locally by the implicit-function theorem where det D != 0).

``analyse_decoupling(plant) -> DecouplingResult``; ``.text()`` renders it, ``.as_dict()`` for JSON.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Mapping

import casadi as ca
import numpy as np
import sympy as sp

from smcgen.core import display
from smcgen.core.interval import prove_sign
from smcgen.core.diskcache import cached, key_digest, plant_fingerprint, source_digest
from smcgen.core.translate import casadi_to_sympy, sympy_const as _sp_const

__all__ = ["DecouplingResult", "SIMPLIFY_OPS", "analyse_decoupling", "InverseTerms", "matrix_inverse",
           "inverse_terms", "BoxProof", "determinant_function", "prove_nonsingular", "declared_box"]

if TYPE_CHECKING:  # annotations only: the plant module imports this one (Plant.decoupling)
    from smcgen.core.plant import Plant

# --- result --------------------------------------------------------------------------------------

@dataclass
class DecouplingResult:
    """Inverse-system decoupling of a plant (:func:`analyse_decoupling`): relative degrees, decoupling
    matrix and its rank and determinant, whether the plant is decouplable and why, the inverse map ``psi``.
    """

    plant: str
    n: int
    inputs: list[str]
    outputs: list[str]
    relative_degrees: list[int | None]
    decoupling_matrix: sp.Matrix | None  # SymPy, g x j
    decoupling_matrix_ca: ca.Function | None  # (x, u, d, theta) -> D
    rank: int
    determinant: sp.Expr | None
    det_factors: list[str]
    det_nominal: float | None
    affine: bool
    decouplable: bool
    reason: str
    sum_equals_n: bool = False
    psi: list[sp.Expr] | None = None  # u = psi(x, v)
    psi_ca: ca.Function | None = None  # (x, v, d, theta) -> u
    lie: list[sp.Expr] = field(default_factory=list)  # y_i^(alpha_i) as functions of (x, u)
    symbols: dict = field(default_factory=dict)

    def text(self, max_chars: int = 600) -> str:
        def sstr(e):
            t = sp.sstr(e)
            return t if len(t) <= max_chars else t[:max_chars] + f" ... ({len(t)} characters; as_dict() has all)"

        L = [f"Inverse-system decoupling of {self.plant}",
             f"  n = {self.n} states, inputs u = ({', '.join(self.inputs)}), outputs y = ({', '.join(self.outputs)})",
             f"  relative degrees alpha = {self.relative_degrees}"
             + (f"  (sum {sum(a for a in self.relative_degrees if a)} {'=' if self.sum_equals_n else '<='} n = {self.n})"
                if all(a is not None for a in self.relative_degrees) else "")]
        for name, a, expr in zip(self.outputs, self.relative_degrees, self.lie):
            if a is not None:
                L.append(f"  {name}^({a}) = {sstr(expr)}")
        if self.decoupling_matrix is not None:
            L.append(f"  decoupling matrix D = d y^(alpha) / d u^T (Eq. 13) = {sstr(self.decoupling_matrix.tolist())}")
            L.append(f"  rank D = {self.rank} (g = {len(self.outputs)})")
        if self.determinant is not None:
            L.append(f"  det D = {sstr(self.determinant)}")
            if self.det_factors:
                L.append(f"  det D = 0 only where one of: {'; '.join(f + ' = 0' for f in self.det_factors)}")
            if self.det_nominal is not None:
                L.append(f"  det D at a test point (nominal state, u = 0 unless singular there) = {self.det_nominal:.6g}")
        if self.decouplable:
            L.append(f"  decouplable: {self.reason}")
            if self.psi is not None:
                for name, ex in zip(self.inputs, self.psi):
                    L.append(f"  psi: {name} = {sstr(ex)}")
            else:
                L.append("  psi: implicit (y^(alpha) is not affine in u): solve phi(x, u) = v for u")
        else:
            L.append(f"  not decouplable: {self.reason}")
        return "\n".join(L)

    def _repr_html_(self) -> str:
        """Notebook display: the facts in a table and :meth:`text`."""
        return display.decoupling_html(self)

    def _repr_markdown_(self) -> str:
        """Notebook display as Markdown."""
        return display.decoupling_markdown(self)

    def as_dict(self) -> dict:
        return {
            "plant": self.plant, "n": self.n, "inputs": self.inputs, "outputs": self.outputs,
            "relative_degrees": self.relative_degrees,
            "decoupling_matrix": None if self.decoupling_matrix is None else [[sp.sstr(e) for e in r] for r in self.decoupling_matrix.tolist()],
            "rank": self.rank, "determinant": None if self.determinant is None else sp.sstr(self.determinant),
            "det_factors": self.det_factors, "det_nominal": self.det_nominal, "affine": self.affine,
            "sum_equals_n": self.sum_equals_n, "decouplable": self.decouplable, "reason": self.reason,
            "psi": None if self.psi is None else [sp.sstr(e) for e in self.psi],
            "lie": [sp.sstr(e) for e in self.lie],
        }


# --- analysis ------------------------------------------------------------------------------------

SIMPLIFY_OPS = 100  # SymPy simplify() only below this operation count (large truth models stay unsimplified)


def _rational(e) -> bool:
    return all(isinstance(a, (sp.Symbol, sp.Number)) or a.is_Add or a.is_Mul or a.is_Pow and a.exp.is_Integer
               for a in sp.preorder_traversal(e))


def _simp(e):
    """simplify() small rational expressions only (transcendental ones can take minutes and gain little)."""
    return sp.simplify(e) if sp.count_ops(e) <= SIMPLIFY_OPS and _rational(e) else e


def _is_zero(expr: ca.SX, fun_args, sym_args, probe) -> bool:
    """Structurally zero, or zero by SymPy; a non-zero value at a probe point proves it is not zero."""
    if expr.is_zero() or all(expr[i].is_zero() for i in range(expr.numel())):
        return True
    f = ca.Function("z", fun_args, [expr])
    for pt in probe:
        v = np.array(f(*pt), dtype=float).ravel()
        if np.any(np.isfinite(v) & (v != 0.0)):
            return False
    vals = casadi_to_sympy(f, sym_args)[0]
    return all(sp.simplify(v) == 0 for v in vals)


def analyse_decoupling(plant: Plant, plant_params: Mapping[str, float] | None = None,
                       symbolic_params: bool = True) -> DecouplingResult:
    """Relative degrees, decoupling matrix, rank, existence condition and inverse map of ``plant``.

    ``symbolic_params``: keep the parameters as symbols (the determinant then shows the parameter
    conditions); the nominal-point evaluation uses the defaults updated by ``plant_params``.
    The result is cached on disk (:func:`smcgen.core.diskcache.cached`), keyed by the plant's
    symbolic definition, the arguments, the sources of this module, the translator and the interval
    prover, and the SymPy and CasADi versions.
    """
    key = key_digest("analyse_decoupling", plant_fingerprint(plant), sorted((plant_params or {}).items()),
                     symbolic_params, source_digest(sys.modules[__name__]), source_digest(sys.modules[casadi_to_sympy.__module__]),
                     source_digest(sys.modules[prove_sign.__module__]), sp.__version__, ca.__version__)
    return cached("decoupling", key, lambda: _analyse_decoupling(plant, plant_params, symbolic_params))


def _analyse_decoupling(plant: Plant, plant_params: Mapping[str, float] | None = None,
                        symbolic_params: bool = True) -> DecouplingResult:
    n, nu, ny = plant.nx, plant.nu, plant.ny
    x, u, d, th = ca.SX.sym("x", n), ca.SX.sym("u", nu), ca.SX.sym("d", plant.nd), ca.SX.sym("theta", len(plant.params))
    # parameter values without the relation checks: a singular parameter choice is an answer here
    vals = plant.params.defaults() | dict(plant_params or {})
    theta_val = np.array([float(vals[nm]) for nm in plant.params.names])
    names, syms = _plant_symbols(plant, theta_val, symbolic_params)
    args = [x, u, d, th]
    sargs = [syms["x"], syms["u"], syms["d"], syms["theta"]]
    alphas, phis = _relative_degrees(plant, x, u, plant.f(x, u, d, th), plant.h(x, th), args, sargs, theta_val)
    res_common = dict(plant=plant.name, n=n, inputs=names["u"], outputs=names["y"], relative_degrees=alphas, symbols=syms)
    if any(a is None for a in alphas):
        bad = [names["y"][i] for i, a in enumerate(alphas) if a is None]
        return DecouplingResult(**res_common, decoupling_matrix=None, decoupling_matrix_ca=None, rank=0,
                                determinant=None, det_factors=[], det_nominal=None, affine=False, decouplable=False,
                                reason=(f"output(s) {', '.join(bad)} have no relative degree: no derivative up to order "
                                        f"n = {n} depends on the input"), lie=[])
    Y = ca.vertcat(*phis)
    Dca = ca.jacobian(Y, u)
    Dfun = ca.Function("D", args, [Dca], ["x", "u", "d", "theta"], ["D"])
    lie_sp = [_simp(e) for e in casadi_to_sympy(ca.Function("phi", args, [Y]), sargs)[0]]
    Dl = casadi_to_sympy(Dfun, sargs)[0]
    Dsp = sp.Matrix(ny, nu, lambda r, c: _simp(Dl[r + c * ny]))
    affine = all(not Dsp[r, c].has(*syms["u"]) for r in range(ny) for c in range(nu))
    theta_subs = dict(zip(syms["theta"], [_sp_const(float(v)) for v in theta_val])) if symbolic_params else {}
    sum_a = sum(alphas)
    found = dict(decoupling_matrix=Dsp, decoupling_matrix_ca=Dfun, affine=affine, lie=lie_sp)
    if ny == nu:
        dm = _determinant(plant, Dsp, Dfun, syms, theta_val, theta_subs)
        if dm.singular:
            return DecouplingResult(**res_common, **found, rank=dm.rank, determinant=dm.det, det_factors=dm.factors,
                                    det_nominal=0.0, decouplable=False, reason=dm.singular)
        det, factors, det_nom, rank = dm.det, dm.factors, dm.nominal, dm.rank
    else:
        det, factors, det_nom, rank = None, [], None, int(Dsp.subs(theta_subs).rank(simplify=True))
    found.update(rank=rank, determinant=det, det_factors=factors, det_nominal=det_nom)
    if rank < ny:
        return DecouplingResult(**res_common, **found, decouplable=False, reason=f"rank D = {rank} < g = {ny} outputs")
    if sum_a > n:
        return DecouplingResult(**res_common, **found, decouplable=False, reason=f"sum of relative degrees {sum_a} > n = {n}")
    params_note = f"; singular where {' or '.join(f + ' = 0' for f in factors)}" if factors else ""
    reason = (f"rank D = {rank} = g, sum alpha = {sum_a} {'=' if sum_a == n else '<'} n = {n}"
              + ("" if sum_a == n else f" (internal dynamics of order {n - sum_a})")
              + (" (single output: trivially decoupled)" if ny == 1 else "") + params_note)
    psi, psi_ca = None, None
    if affine and ny == nu:
        psi, psi_ca, syms["v"] = _affine_inverse(Y, Dca, Dsp, args, sargs, names["y"], alphas)
    return DecouplingResult(**res_common, **found, decouplable=True, reason=reason, sum_equals_n=(sum_a == n),
                            psi=psi, psi_ca=psi_ca)


def _plant_symbols(plant: Plant, theta_val: np.ndarray, symbolic_params: bool) -> tuple[dict, dict]:
    """Scalar names of the states, inputs, disturbances and outputs (``x``, ``u``, ``d``, ``y``) and
    SymPy symbols of the first three and of the parameters (``theta``: numbers when not ``symbolic_params``)."""
    def scalar_names(signals):
        return [s.name if s.size == 1 else f"{s.name}{i}" for s in signals for i in range(s.size)]

    names = {"x": scalar_names(plant.states), "u": scalar_names(plant.inputs), "d": scalar_names(plant.disturbances),
             "y": scalar_names(plant.outputs)}
    syms = {k: [sp.Symbol(nm, real=True) for nm in names[k]] for k in ("x", "u", "d")}
    syms["theta"] = ([sp.Symbol(nm, positive=True) if (c := plant.params[nm].conditions) and c[0].text == "> 0"
                      else sp.Symbol(nm, real=True) for nm in plant.params.names] if symbolic_params
                     else [_sp_const(float(v)) for v in theta_val])
    return names, syms


def _relative_degrees(plant: Plant, x, u, xdot, y, args, sargs, theta_val) -> tuple[list[int | None], list[ca.SX]]:
    """Each output's relative degree (None: no derivative up to order n depends on ``u``) and its
    derivative of that order (the Lie derivative ``phi_i``)."""
    n, nu = plant.nx, plant.nu
    rng0 = np.random.default_rng(1)
    probe = [[np.asarray(plant.x0, dtype=float) + 0.05 * rng0.standard_normal(n), 0.1 + 0.3 * rng0.random(nu),
              np.asarray(plant.d_nominal, dtype=float), theta_val] for _ in range(3)]
    alphas: list[int | None] = []
    phis: list[ca.SX] = []
    for i in range(plant.ny):
        phi = y[i]
        a = None
        for k in range(1, n + 1):
            phi = ca.mtimes(ca.jacobian(phi, x), xdot)
            if not _is_zero(ca.jacobian(phi, u), args, sargs, probe):
                a = k
                break
        alphas.append(a)
        phis.append(phi)
    return alphas, phis


@dataclass
class _Determinant:
    """``det D`` of a square decoupling matrix: factored, its parameter factors, a non-zero value
    at a sampled point, the rank; ``singular`` says why D is singular (empty when it is not)."""

    det: object
    factors: list
    nominal: float | None
    rank: int
    singular: str = ""


def _determinant(plant: Plant, Dsp: sp.Matrix, Dfun: ca.Function, syms: dict, theta_val: np.ndarray,
                 theta_subs: dict) -> _Determinant:
    """``det D``, symbolic where small (else evaluated through CasADi), and one point where it is not zero."""
    ny, nu, n = plant.ny, plant.nu, plant.nx
    det = Dsp.det(method="berkowitz") if ny > 1 else Dsp[0, 0]
    small = sp.count_ops(det) <= SIMPLIFY_OPS
    det = (sp.factor(sp.simplify(det)) if _rational(det) else sp.factor(det)) if small else det
    det_p = (_simp(det.subs(theta_subs)) if small else det.subs(theta_subs)) if det != 0 else det
    if det == 0 or det_p == 0:
        rank = int(Dsp.subs(theta_subs).rank(simplify=True))
        where = "identically" if det == 0 else "identically in (x, u) for these parameter values"
        num, _ = sp.fraction(sp.together(det))
        factors = [sp.sstr(fct) for fct, _ in sp.factor_list(num)[1] if fct.free_symbols] if det != 0 else []
        return _Determinant(det, factors, 0.0, rank,
                            singular=(f"the decoupling matrix is singular: det D = 0 {where} "
                                      f"(rank {rank} < g = {ny}); y^(alpha) cannot be assigned independently"
                                      + (f" [det D = {sp.sstr(det)}]" if det != 0 else "")))
    factors = []
    if small:
        num, den = sp.fraction(sp.together(det))
        factors = [sp.sstr(fct) for fct, _ in sp.factor_list(num)[1] if fct.free_symbols]
    rng = np.random.default_rng(0)
    points = [(np.asarray(plant.x0, dtype=float), np.zeros(nu))]
    points += [(np.asarray(plant.x0, dtype=float) + 0.1 * rng.standard_normal(n), 0.1 + 0.5 * rng.random(nu)) for _ in range(3)]
    det_nom = None
    for xp, up in points:  # one non-zero value proves det D is not identically zero
        subs = {**dict(zip(syms["x"], [_sp_const(float(v)) for v in xp])), **dict(zip(syms["u"], [_sp_const(float(v)) for v in up])),
                **dict(zip(syms["d"], [_sp_const(float(v)) for v in plant.d_nominal])), **theta_subs}
        if small:
            det_nom = _num(det.subs(subs))
        else:  # large expression: evaluate D numerically through CasADi
            det_nom = float(np.linalg.det(np.array(Dfun(xp, up, np.asarray(plant.d_nominal, dtype=float), theta_val))))
        if det_nom != 0.0 and np.isfinite(det_nom):
            break
    return _Determinant(det, factors, det_nom, ny)


def _affine_inverse(Y, Dca, Dsp, args, sargs, names_y, alphas):
    """The inverse map of an input-affine square plant, ``u = psi(x, v) = D^-1 (v - b)`` (Eq. 15):
    SymPy ``psi``, the CasADi function ``psi(x, v, d, theta)`` and the symbols of ``v``."""
    x, u, d, th = args
    ny, nu = Dca.shape
    vsym = ca.SX.sym("v", ny)
    b0 = ca.substitute(Y, u, ca.DM.zeros(nu))
    D0 = ca.substitute(Dca, u, ca.DM.zeros(nu))
    psi_ca = ca.Function("psi", [x, vsym, d, th], [ca.solve(D0, vsym - b0)], ["x", "v", "d", "theta"], ["u"])
    sv = [sp.Symbol(f"{nm}_d{a}", real=True) for nm, a in zip(names_y, alphas)]
    bl = [sp.simplify(e) for e in casadi_to_sympy(ca.Function("b0", args, [b0]), sargs)[0]]
    psi = list(sp.simplify(Dsp.inv() * (sp.Matrix(sv) - sp.Matrix(bl))))
    return psi, psi_ca, sv


def _num(e) -> float:
    try:
        return float(sp.N(e, 30))
    except (TypeError, ValueError):
        return float("nan")


# --- the inverse system as SX, for a law ---------------------------------------------------------

@dataclass
class InverseTerms:
    """The inverse system of a plant (Eq. 15) in the SX a law gives: ``y^(alpha) = b(x) + D(x) u``.

    Attributes
    ----------
    b : casadi.SX
        ``y^(alpha)`` at ``u = 0`` (g x 1).
    D : casadi.SX
        The decoupling matrix ``d y^(alpha) / d u^T`` (g x j), derived from the plant's graph.
    Dinv : casadi.SX
        Its inverse (``"exact"``: :func:`matrix_inverse`) or the inverse of its diagonal
        (``"diagonal"``: each input assigned to its own output, the couplings ignored).
    affine : bool
        True when ``D`` does not depend on ``u`` (then ``u = Dinv (v - b)`` is the inverse map).
    relative_degrees : list[int]
    phi : casadi.SX
        ``y^(alpha)`` as a function of the given ``x`` and of the SX ``u`` below.
    u : casadi.SX
        The input symbol ``phi`` and ``D`` depend on.
    """

    b: ca.SX
    D: ca.SX
    Dinv: ca.SX
    affine: bool
    relative_degrees: list
    phi: ca.SX
    u: ca.SX


def matrix_inverse(D: ca.SX) -> ca.SX:
    """Symbolic inverse of a square SX matrix: a 2 x 2 triangular one by substitution
    (``[[1/a, 0], [-c/(a d), 1/d]]`` for ``[[a, 0], [c, d]]``, and its transpose form), any other by
    CasADi's symbolic inverse."""
    if D.shape == (2, 2):
        a, b, c, d = D[0, 0], D[0, 1], D[1, 0], D[1, 1]
        if b.is_zero() and not c.is_zero():
            return ca.vertcat(ca.horzcat(1.0 / a, 0.0), ca.horzcat(-c / (a * d), 1.0 / d))
        if c.is_zero() and not b.is_zero():
            return ca.vertcat(ca.horzcat(1.0 / a, -b / (a * d)), ca.horzcat(0.0, 1.0 / d))
        if b.is_zero() and c.is_zero():
            return ca.diag(ca.vertcat(1.0 / a, 1.0 / d))
    return ca.inv(D)


def inverse_terms(plant: Plant, x, d, theta, variant: str = "exact") -> InverseTerms:
    """Relative degrees (structural, Lie derivatives), ``b(x)``, ``D(x)`` and its inverse for ``plant``,
    with the plant's state, disturbance and parameters replaced by the SX ``x``, ``d``, ``theta``
    (e.g. a law's measured outputs and nominal-model parameters).  Square plants only."""
    if variant not in ("exact", "diagonal"):
        raise ValueError(f"inverse variant {variant!r} not in ('exact', 'diagonal')")
    n, nu, ny = plant.nx, plant.nu, plant.ny
    if nu != ny:
        raise ValueError(f"plant {plant.name}: {nu} inputs and {ny} outputs; the inverse system needs a square plant")
    xs, us, ds, ts = (ca.SX.sym(nm, k) for nm, k in (("x", n), ("u", nu), ("d", plant.nd), ("th", len(plant.params))))
    xdot = plant.f(xs, us, ds, ts)
    y = plant.h(xs, ts)
    phis, alphas = [], []
    for i in range(ny):
        phi = y[i]
        a = None
        for k in range(1, n + 1):
            phi = ca.mtimes(ca.jacobian(phi, xs), xdot)
            if ca.depends_on(phi, us):
                a = k
                break
        if a is None:
            raise ValueError(f"plant {plant.name}: output {i} has no relative degree (no derivative up to order {n} depends on u)")
        phis.append(phi)
        alphas.append(a)
    Y = ca.vertcat(*phis)
    D = ca.jacobian(Y, us)
    affine = not ca.depends_on(D, us)
    b = ca.substitute(Y, us, ca.DM.zeros(nu))
    Dinv = matrix_inverse(D) if variant == "exact" else ca.diag(ca.vertcat(*[1.0 / D[i, i] for i in range(nu)]))
    sub_from = ca.vertcat(xs, ds, ts)
    sub_to = ca.vertcat(x, d, theta)
    b, D, Dinv, Y = (ca.substitute(e, sub_from, sub_to) for e in (b, D, Dinv, Y))
    return InverseTerms(b, D, Dinv, affine, alphas, Y, us)


# --- det D != 0 over a box of operating points --------------------------------------------------------

@dataclass
class BoxProof:
    """``det D`` of a plant on a box of (state, input, disturbance, parameter) values (:func:`prove_nonsingular`)."""

    plant: str
    box: dict  # name -> (lo, hi) of the ranges that are not fixed
    fixed: dict  # name -> value of the others
    proved: bool
    sign: int
    boxes: int
    min_abs_det: float
    unresolved: list  # [(ranges {name: (lo, hi)}, det at the centre)]
    sign_change: bool
    witness: dict | None = None  # a sampled point where det D has the sign opposite to the box's nominal point

    def text(self) -> str:
        rng = ", ".join(f"{k} in [{lo:g}, {hi:g}]" for k, (lo, hi) in self.box.items())
        if self.proved:
            return (f"det D of {self.plant} is {'positive' if self.sign > 0 else 'negative'} on the whole box {rng} "
                    f"(interval arithmetic, {self.boxes} sub-boxes; |det D| >= {self.min_abs_det:.4g})")
        where = "; ".join(", ".join(f"{k} in [{lo:.4g}, {hi:.4g}]" for k, (lo, hi) in r.items()) + f" (det at centre {v:.4g})"
                          for r, v in self.unresolved[:3])
        wit = ""
        if self.witness:
            wit = "det D = {:.4g} at {}; ".format(self.witness["det"], ", ".join(f"{k} = {v:.4g}" for k, v in self.witness.items()
                                                                               if k != "det"))
        return (f"det D of {self.plant} NOT proved nonzero on {rng}: "
                + ("it changes sign (a singular point is inside); " if self.sign_change else "") + wit
                + f"{len(self.unresolved)} sub-boxes unresolved after {self.boxes}, e.g. {where}")


def determinant_function(plant: Plant) -> tuple[ca.Function, list[str]]:
    """``det D(x, u, d, theta)`` of a square plant as a CasADi function of one stacked vector, and the names
    of its entries (states, inputs, disturbances, parameters), from the plant's graph."""
    n, nu = plant.nx, plant.nu
    xs, us, ds, ts = (ca.SX.sym(nm, k) for nm, k in (("x", n), ("u", nu), ("d", plant.nd), ("th", len(plant.params))))
    t = inverse_terms(plant, xs, ds, ts)
    D = ca.substitute(t.D, t.u, us)
    v = ca.vertcat(xs, us, ds, ts)
    names = ([s.name for s in plant.states] + [s.name for s in plant.inputs] + [s.name for s in plant.disturbances]
             + list(plant.params.names))
    return ca.Function("detD", [v], [ca.det(D)]), names


def declared_box(plant: Plant) -> dict[str, tuple[tuple[float, float], str]]:
    """The plant's declared ranges by name: ``{name: ((lo, hi), where from)}`` (docs/equations.md#sall-analysis-round-two).

    A state over its own declared ``range``, else over the declared range of an output that is
    that state (``h`` the state itself); an input or a disturbance over its declared range.
    Quantities without a range are left out (a caller fixes them at the nominal point).
    """
    x, th = ca.SX.sym("x", plant.nx), ca.SX.sym("th", len(plant.params))
    h = plant.h(x, th)
    out = {}
    for j, sg in enumerate(plant.states):
        if getattr(sg, "range", None) is not None:
            out[sg.name] = ((float(sg.range[0]), float(sg.range[1])), f"declared range of the state {sg.name}")
            continue
        for i, og in enumerate(plant.outputs):
            if getattr(og, "range", None) is not None and ca.is_equal(ca.simplify(h[i] - x[j]), ca.SX(0.0)):
                out[sg.name] = ((float(og.range[0]), float(og.range[1])), f"declared range of the output {og.name} (= the state {sg.name})")
                break
    for kind, signals in (("input", plant.inputs), ("disturbance", plant.disturbances)):
        for sg in signals:
            if getattr(sg, "range", None) is not None and sg.size == 1:
                out[sg.name] = ((float(sg.range[0]), float(sg.range[1])), f"declared range of the {kind} {sg.name}")
    return out


def prove_nonsingular(plant: Plant, box: Mapping[str, tuple[float, float]], max_boxes: int = 200000,
                      samples: int = 20000, seed: int = 0) -> BoxProof:
    """Prove ``det D != 0`` on a box by interval arithmetic (:mod:`smcgen.core.interval`).

    ``box`` gives ranges by name (states, inputs, disturbances, parameters); every other quantity is
    fixed at the plant's nominal point (x0, u = 0, d nominal, default parameters).  ``samples``
    random points of the box are also evaluated: one with the sign opposite to the nominal point's
    is a witness that det D vanishes inside (reported with the point).
    """
    f, names = determinant_function(plant)
    nominal = list(plant.x0) + [0.0] * plant.nu + list(plant.d_nominal) + [plant.params.defaults()[p] for p in plant.params.names]
    unknown = set(box) - set(names)
    if unknown:
        raise ValueError(f"plant {plant.name}: box names {sorted(unknown)} are not states, inputs, disturbances or parameters")
    lo = np.array([box[nm][0] if nm in box else v for nm, v in zip(names, nominal)], dtype=float)
    hi = np.array([box[nm][1] if nm in box else v for nm, v in zip(names, nominal)], dtype=float)
    res = prove_sign(f, lo, hi, max_boxes=max_boxes)
    idx = [i for i, nm in enumerate(names) if nm in box]
    unres = [({names[i]: (float(a[i]), float(b[i])) for i in idx}, v) for a, b, v in res.unresolved]
    witness = None
    sign_change = res.sign_change
    if samples and not res.proved:
        rng = np.random.default_rng(seed)
        V = lo + (hi - lo) * rng.random((int(samples), lo.size))
        dets = np.array(f.map(V.shape[0])(V.T)).ravel()
        nominal_det = float(np.array(f(np.array(nominal, dtype=float))).ravel()[0])
        ref = float(np.sign(nominal_det)) or 1.0
        opp = np.flatnonzero(np.sign(dets) != ref)
        if opp.size:
            j = opp[np.argmax(np.abs(dets[opp]))]
            witness = {names[i]: float(V[j, i]) for i in idx} | {"det": float(dets[j])}
            sign_change = True
    return BoxProof(plant.name, {names[i]: (float(lo[i]), float(hi[i])) for i in idx},
                    {nm: float(v) for nm, v in zip(names, nominal) if nm not in box}, res.proved, res.sign, res.boxes,
                    res.min_abs, unres, sign_change, witness)
