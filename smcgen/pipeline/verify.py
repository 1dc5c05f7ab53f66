"""Verification semantics: the generated C closed loop against the Python reference, sample by sample.

A law/scene pair passes when every state and law output of the C loop equals the reference within
the relative tolerance ``tol`` (default 1e-9; in double the two are bit-identical, which is
reported separately) and the C loop's status is what the contract says it must be.  The
reference evaluates the step without its guard, so a reference that blows up (a parameter set kept
although it breaks a condition) is compared up to the first sample the guard rejects
(:meth:`~smcgen.core.simulate.ClosedLoop.guarded_samples`: a non-finite or out-of-range input, a
non-finite output); from there on the C step holds its last valid outputs by design, so its status
must then be non-zero.
"""
from __future__ import annotations

import numpy as np

from smcgen.cbuild.compiled import run_c, run_driver
from smcgen.core.simulate import compare

from .scenes import with_law_params
from .user import float_bound

__all__ = ["TOLERANCE", "FLOAT_ENVELOPE_BOUND", "verify_pairs", "law_scene", "verify_loop", "verify_one",
           "scene_float_bound", "float_envelope"]

TOLERANCE = 1e-9  # max relative difference of states and outputs (the scale is each signal's max |value|)
# The float build's closed loop: max over plant states of max_k |x_float - x_double| / max_k |x_double|.
# Stated default for a law without a measured bound (model files set FLOAT_BOUND); the bundled laws'
# measured envelopes are 2.4e-7 .. 2.2e-2 (tests/test_c_float.py).
FLOAT_ENVELOPE_BOUND = 1e-3


def verify_pairs(case, law_key=None, scenario=None):
    """``(scene, law key)`` of every verified pair of ``case`` (optionally one law / one scene)."""
    for sc in case.scenarios():
        if not sc.verify or (scenario and sc.key != scenario):
            continue
        for key in sc.laws:
            if law_key is None or key == law_key:
                yield sc, key


def law_scene(case, key: str):
    """The first verified scene of ``case`` that runs ``key`` (as ``smcgen run`` verifies it)."""
    for sc, k in verify_pairs(case):
        if k == key:
            return sc
    return None


def verify_loop(cl, tol: float = TOLERANCE) -> dict:
    """Run ``cl`` with the reference and with the generated C and compare them (see module doc)."""
    ref = cl.run_reference()
    c = run_c(cl)
    k_div = cl.guarded_samples(ref)
    d = compare(ref, c, k_div)
    expected_status = (0,) if k_div == cl.N else (1, 2, 3)  # after a blow-up: non-finite or out-of-range input, non-finite result
    d.update({"samples": cl.N, "compared_samples": k_div,
              "reference_diverged_at": None if k_div == cl.N else float(ref.t[k_div]),
              "ref_wall_s": ref.wall_time, "c_wall_s": c.wall_time, "c_status": c.status,
              "passed": bool(d["max_rel_dx"] <= tol and d["max_rel_du"] <= tol and c.status in expected_status and k_div > 0)})
    return d


def verify_one(case, sc, key, horizon=None, tol: float = TOLERANCE, law_params=None) -> dict:
    """Verify law ``key`` on scene ``sc`` of ``case`` (the first ``horizon`` seconds when given;
    ``law_params`` replaces some of the law's parameters, e.g. from ``--params`` / ``--set``)."""
    cl = with_law_params(sc.closed_loop(case, key), law_params)
    if horizon is not None:
        cl = cl.truncated(max(1, int(round(horizon / cl.law.Ts))))
    d = verify_loop(cl, tol)
    return {"case": case.key, "scenario": sc.key, "law": key, **d}


def scene_float_bound(case, law_key: str, scene_key: str) -> float:
    """The bound on the float build's closed-loop envelope of a law on a scene.

    The one definition the pytest plugin's ``float[SCENE]`` check and ``smcgen pil`` both use: the
    model file's ``FLOAT_BOUND`` for this law and scene (:func:`smcgen.pipeline.user.float_bound`),
    else :data:`FLOAT_ENVELOPE_BOUND`.

    Parameters
    ----------
    case : CaseStudy
        The law's case study (a model file's case carries its module).
    law_key, scene_key : str
        The law and the scene.

    Returns
    -------
    float
        The bound on :func:`float_envelope`.
    """
    mod = getattr(case, "module", None)
    bound = None
    if mod is not None:
        bound = float_bound(mod, law_key, scene_key, [sc.key for sc, _ in verify_pairs(case, law_key)])
    return FLOAT_ENVELOPE_BOUND if bound is None else bound


def float_envelope(cl, bound: float = FLOAT_ENVELOPE_BOUND) -> dict:
    """The float build of ``cl``'s law driving the (double) plant, against the double reference.

    The figure is the closed-loop envelope ``max_j max_k |x_f,j - x_d,j| / max_k |x_d,j|`` over the
    plant states ``j``, up to the first sample where either run's step status is not OK; it passes
    when it is at most ``bound`` and both runs have compared samples.  (Per step, a float law on a
    discontinuous switching function can differ by a whole switching gain; the plant filters that,
    so the state envelope is the meaningful figure, see tests/test_c_float.py.)
    """
    ref = cl.run_reference()
    f = run_driver(cl, "float")
    n_ref = cl.guarded_samples(ref)  # the double step rejects this sample (non-finite or out-of-range input, ...)
    bad = np.flatnonzero(f.status_per_step != 0)
    n = min(n_ref, int(bad[0]) if bad.size else cl.N)
    xd, xf = ref.x[:n], f.x[:n]
    scale = np.max(np.abs(xd), axis=0) if n else np.ones(cl.plant.nx)
    scale = np.where(scale > 0, scale, 1.0)
    env = float(np.max(np.max(np.abs(xf - xd), axis=0) / scale)) if n else float("inf")
    return {"samples": cl.N, "compared_samples": n, "envelope": env, "bound": float(bound),
            "float_status": f.status, "passed": bool(n > 0 and env <= bound)}
