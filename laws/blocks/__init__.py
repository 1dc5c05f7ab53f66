"""Reusable symbolic building blocks of control laws.

* :mod:`.gl` -- Grunwald-Letnikov fractional operators (``gl_weights``, ``split_dot``, ``gl_derivative``)
* :mod:`.soe` -- GL with a sum-of-exponentials tail (``SOE``, ``soe_fit``, ``soe_derivative``), O(J0 + M) per step
* :mod:`.oustaloup` -- the recursive Oustaloup approximation (``oustaloup_derivative``) and its accuracy
* :mod:`.fractional` -- the fractional operator by a law's chosen method (``fractional_derivative``)
* :mod:`.memory` -- sample counter, delay lines, backward differences, integrals, held first values
* :mod:`.tde` -- time-delay estimation of the lumped unknown dynamics (``tde_estimate``)
* :mod:`.surfaces`, :mod:`.fontsm` -- sliding surfaces (GTSMS, GFOFTSMS, FONTSM)
* :mod:`.switching` -- sign and boundary-layer saturations (``switching_function``)
* :mod:`.powers` -- powers ``sig(x)^c`` read as ``pow`` or as ``exp(c log|x|)`` with one log per base
* :mod:`.reaching`, :mod:`.super_twisting` -- super-twisting reaching laws and their states
* :mod:`.adaptive`, :mod:`.estimators` -- adaptive gains and approximating networks
* :mod:`.pid` -- (intelligent) PID terms

One style
---------
A **block** is a function whose first argument is the law's
:class:`~smcgen.core.law.StepBuilder` ``b``::

    est = tde_estimate(b, "tde", y, chi, d, order=1)      # memory under the prefix "tde"
    s, bracket = gfoftsm_surface(b, "gfoftsm", e, eta, Upsilon, iota, p / q, phi, L, fractional="gl")
    ...
    est.commit(u_applied)                                  # the update that needs the applied input

* After ``b`` comes ``name`` when the block keeps memory or may be used twice in one law: the
  prefix of its state slots and of its tags.  Then its input expressions, its gains (expressions:
  tunable parameters or adapted values), and its structural choices (orders, memory lengths,
  schemes) as explicit arguments -- a block never reads ``b.law.options``.
* It returns its outputs: an expression, a tuple, or a small result object whose attributes are
  the outputs.  A block whose memory update needs a value the law computes after the block (the
  applied input of a TDE, the freeze condition of an anti-windup integral or of an adaptation,
  the rate of a super-twisting state) returns a result with one method, ``commit(...)``, that the
  law calls exactly once; a law whose slot was never updated is refused when it is built.  Every
  other block updates its memory itself.
* It tags its named intermediates with :meth:`~smcgen.core.law.StepBuilder.tag`: the equation
  they implement (the paper's "Eq. (n)" or a docs/equations.md anchor) and their role, so the
  generated C shows ``/* s: sliding variable (Eq. 30) */`` where each is computed and the analysis
  finds them by role.  A block a law uses at most once (a surface, the TDE, an estimator, a
  reaching law) tags with the paper's symbols (``s``, ``G_hat``, ``g0_hat``, ``sdot``); a block a law
  may use several times (integrals, fractional operators, differences, held values) tags with its
  ``name``.
* Memory that several blocks of one law share (the sample counter ``k``) is created once through
  :meth:`~smcgen.core.law.StepBuilder.shared`.
* **Helpers** -- functions of expressions or numbers such as ``gl_weights``, ``split_dot``,
  ``bspline_activation``, ``hermite_type``, ``sign``, ``sat_paper`` and the reaching-law right-hand
  sides ``sta``, ``msta1``, ``msta2``, ``fsta`` -- take no builder, allocate nothing and tag
  nothing; the block that uses them tags their results.
"""

__all__ = ["adaptive", "estimators", "fontsm", "fractional", "gl", "memory", "oustaloup", "pid", "powers", "reaching", "soe",
           "super_twisting", "surfaces", "switching", "tde"]
