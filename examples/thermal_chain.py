"""Three thermal masses in a row: a user's own plant of relative degree 3 at 20 degC, with a PI law of its own.

A heater of power P warms mass 1; heat flows through mass 2 to mass 3, whose temperature T3 is
measured and which loses heat to the ambient (20 degC) and to a fan (the disturbance P_fan):

    C1 dT1/dt = P - k12 (T1 - T2)
    C2 dT2/dt = k12 (T1 - T2) - k23 (T2 - T3)
    C3 dT3/dt = k23 (T2 - T3) - ka (T3 - Ta) - P_fan

P reaches T3 through two integrations more than it reaches T1: the relative degree of T3 is 3
(``smcgen --model thermal_chain.py inspect thermal_chain`` shows it).  The plant starts at the
ambient temperature, so the generic scenes are centred on T3 = 20 degC: the step scene asks for
20 + 5 degC, the sine scene for 20 + 2 sin(2 pi 0.2 t) degC.

The law is :class:`pi_law.PI` (``examples/pi_law.py``, beside this file) with its condition
replaced by one that reads the plant: ``conditions()`` linearises ``self.plant`` (the plant model
smcgen gives the law) at its initial state and requires the closed loop of the linearisation with
the PI gains to be stable.
"""
import casadi as ca
import numpy as np

from pi_law import PI
from smcgen.core import CheckResult, Param, ParamSet, Plant, Signal, positive
from smcgen.core.decoupling import analyse_decoupling

TS = 0.01  # s
HORIZON = 10.0  # s
STEP = 5.0  # K above the operating point
SINE = (2.0, 0.2)  # K, Hz
T_RANGE = (-50.0, 400.0)  # degC: a reading outside is a sensor fault
DISTURBANCE = {"P_fan": [(0.0, 0.0), (5.0, 0.0), (5.01, 2.0)]}  # a 2 W fan switched on at 5 s


class ThermalChain(Plant):
    """Three lumped thermal masses in series, heated at one end, measured at the other."""

    name = "thermal_chain"
    title = "Three-mass thermal chain"
    states = (Signal("T1", "degC", "heated mass"), Signal("T2", "degC", "middle mass"), Signal("T3", "degC", "measured mass"))
    x0 = (20.0, 20.0, 20.0)
    inputs = (Signal("P", "W", "heater power"),)
    disturbances = (Signal("P_fan", "W", "heat taken by the fan"),)
    d_nominal = (0.0,)
    outputs = (Signal("T3", "degC", "measured temperature", range=T_RANGE, range_reason="sensor span"),)
    params = ParamSet([
        Param("C", 1.0, unit="J/K", doc="heat capacity of each mass", conditions=(positive(),), source="user"),
        Param("k12", 5.0, unit="W/K", doc="conductance mass 1 - mass 2", conditions=(positive(),), source="user"),
        Param("k23", 5.0, unit="W/K", doc="conductance mass 2 - mass 3", conditions=(positive(),), source="user"),
        Param("ka", 1.0, unit="W/K", doc="conductance mass 3 - ambient", conditions=(positive(),), source="user"),
        Param("Ta", 20.0, unit="degC", doc="ambient temperature", source="user"),
    ])

    def dynamics(self, x, u, d, th):
        q12, q23 = th.k12 * (x.T1 - x.T2), th.k23 * (x.T2 - x.T3)
        return ca.vertcat((u.P - q12) / th.C, (q12 - q23) / th.C, (q23 - th.ka * (x.T3 - th.Ta) - d.P_fan) / th.C)


class ChainPI(PI):
    """PI whose stability condition is computed from the plant model (``self.plant``)."""

    def __init__(self, Ts, **kw):
        super().__init__(Ts, **kw)
        self.assumptions = ParamSet()  # PI's motor model (a, b) is not used: the condition reads the plant itself

    def math(self):
        return [m for m in super().math() if not (isinstance(m, tuple) and m[0] == "closed loop (no limits)")]

    def conditions(self, values, assumptions=None):
        plant = self.plant  # the plant smcgen gives the law: the model file's ThermalChain
        x, u = ca.SX.sym("x", plant.nx), ca.SX.sym("u", plant.nu)
        d, th = np.asarray(plant.d_nominal, dtype=float), plant.theta(None)
        xdot, y = plant.f(x, u, d, th), plant.h(x, th)
        lin = ca.Function("linearisation", [x, u], [ca.jacobian(xdot, x), ca.jacobian(xdot, u), ca.jacobian(y, x)])
        A, B, Cy = (np.array(m) for m in lin(np.asarray(plant.x0, dtype=float), 0.0))
        Kp, Ki = values["Kp"], values["Ki"]
        # e = r - y, I' = e, P = Kp e + Ki I: state (x, I)
        Acl = np.block([[A - Kp * B @ Cy, Ki * B], [-Cy, np.zeros((1, 1))]])
        worst = float(np.max(np.linalg.eigvals(Acl).real))
        alpha = analyse_decoupling(plant).relative_degrees[0]
        return [
            CheckResult("closed_loop_poles", "max Re(eig) < 0 of the PI loop on the plant linearised at x0", "linearisation",
                        worst < 0, value=worst, bound=0.0, relation="<",
                        detail=f"Kp = {Kp:g} W/K, Ki = {Ki:g} W/(K s); plant relative degree {alpha}"),
            CheckResult("sampling", "Ts max|eig| < 0.5 (the fastest mode is resolved at Ts)", "sampling",
                        self.Ts * float(np.max(np.abs(np.linalg.eigvals(Acl)))) < 0.5,
                        value=self.Ts * float(np.max(np.abs(np.linalg.eigvals(Acl)))), bound=0.5, required=False),
        ]


LAWS = [
    ChainPI(TS, name="thermal_pi", title="Thermal chain PI (heater limited to 0-100 W)", output="T3", control="P",
            unit="degC", u_limits=(0.0, 100.0), gains={"Kp": 10.0, "Ki": 10.0},
            input_ranges={"T3": T_RANGE, "T3_ref": T_RANGE}),
]
