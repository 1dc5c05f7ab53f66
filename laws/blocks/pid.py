"""(Intelligent) PID terms."""
from __future__ import annotations


def ipid_term(e, int_e, edot, Kp, Ki, Kd):
    """delta(e) = K_p e + K_i int e + K_d edot (seed 000 Eq. 22)."""
    return Kp * e + Ki * int_e + Kd * edot
