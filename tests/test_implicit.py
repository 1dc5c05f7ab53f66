"""Oracles of the implicit (backward-Euler) sign and super-twisting steps: closed form vs a brute-force
solve of the backward-Euler inclusion (bisection of its monotone set-valued map)."""
import casadi as ca
import numpy as np
import pytest

from smcgen.core.params import ParameterError
from smcgen.laws.blocks.reaching import sta_inclusion
from smcgen.laws.blocks.switching import check_discretisation, implicit_sign

RNG = np.random.default_rng(22)


def _brute(a, c, d, z):
    """The s with z in a s + c sig(s)^(1/2) + d Sgn(s), by bisection of that monotone set-valued map."""
    F = lambda s: a * s + c * np.sign(s) * np.sqrt(abs(s)) + d * np.sign(s)  # noqa: E731  (single-valued for s != 0)
    if -d <= z <= d:  # 0 in F(0) - z = [-d, d] - z
        return 0.0
    lo, hi = (0.0, abs(z) / a) if z > 0 else (-abs(z) / a, 0.0)
    for _ in range(400):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if F(mid) < z else (lo, mid)
    return 0.5 * (lo + hi)


def _sym_inclusion():
    z, a, c, d = ca.SX.sym("z"), ca.SX.sym("a"), ca.SX.sym("c"), ca.SX.sym("d")
    return ca.Function("inc", [z, a, c, d], list(sta_inclusion(z, a, c, d)))


def test_sign_closed_form_solves_the_inclusion_and_matches_brute_force():
    for _ in range(300):
        s_free = RNG.normal() * 10.0 ** RNG.uniform(-4, 1)
        gT = 10.0 ** RNG.uniform(-4, 0)
        v = float(implicit_sign(ca.DM(s_free), ca.DM(gT)))
        s1 = s_free - gT * v
        assert -1.0 <= v <= 1.0
        if s1 != 0.0:  # v in Sgn(s1)
            assert abs(s1) < 1e-12 * max(1.0, abs(s_free)) or v == np.sign(s1)
        sb = _brute(1.0, 0.0, gT, s_free)  # min (s - s_free)^2/2 + gT |s|
        assert s1 == pytest.approx(sb, rel=1e-12, abs=1e-15 * max(1.0, abs(s_free)))


def test_sta_closed_form_matches_brute_force_and_the_implicit_euler_equations():
    inc = _sym_inclusion()
    for _ in range(300):
        a = 1.0 + 10.0 ** RNG.uniform(-6, 0)
        c, d = 10.0 ** RNG.uniform(-4, 0), 10.0 ** RNG.uniform(-8, -1)
        z = RNG.normal() * 10.0 ** RNG.uniform(-8, 2)
        s, sq, v = (float(x) for x in inc(z, a, c, d))
        assert s == pytest.approx(_brute(a, c, d, z), rel=1e-12, abs=1e-300)
        assert sq * sq == pytest.approx(abs(s), rel=1e-12, abs=1e-300) and np.sign(sq) == np.sign(s)
        # the equation a s + c sig(s)^(1/2) + d v = z with v in Sgn(s)
        assert a * s + c * sq + d * v == pytest.approx(z, rel=1e-12, abs=1e-15 * d)
        assert -1.0 <= v <= 1.0 and (s == 0.0 or v == np.sign(s))


def test_sta_inclusion_dead_zone_and_branch_edges():
    inc = _sym_inclusion()
    s, sq, v = (float(x) for x in inc(0.5e-3, 1.0, 0.1, 1e-3))  # |z| <= d: s = 0, v = z / d
    assert (s, sq, v) == (0.0, 0.0, 0.5)
    s, sq, v = (float(x) for x in inc(-2.0, 1.0, 0.0001, 1.0))  # r^2 + 1e-4 r = 1
    assert v == -1.0 and s == pytest.approx(-((-1e-4 + np.sqrt(1e-8 + 4.0)) / 2) ** 2, rel=1e-14)


def test_discretisation_option_error_names_value_and_condition():
    with pytest.raises(ParameterError, match=r"law: option discretisation = 'backward' violates discretisation in \('explicit', 'implicit'\)"):
        check_discretisation("law", "backward")
