"""Reusable symbolic building blocks of control laws.

* :mod:`.fractional` -- Grunwald-Letnikov fractional derivative / integral (``gl_weights``, ``gl_derivative``)
* :mod:`.memory` -- delay lines, sample counter, backward differences, integrators
* :mod:`.tde` -- time-delay estimation of the lumped unknown dynamics (``tde_estimate``)
* :mod:`.surfaces` -- sliding surfaces (GTSMS, GFOFTSMS, FONTSM, ...)
* :mod:`.switching` -- sign, boundary-layer saturation
* :mod:`.adaptive` -- adaptive gains and networks (cubic B-spline RBF network, ...)
* :mod:`.pid` -- (intelligent) PID terms
"""
