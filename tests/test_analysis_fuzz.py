"""Structural mutations through the model-file API: the verdict never depends on the cache, never an internal error.

docs/equations.md#sall-analysis-round-two.  A model file declares the README's motor plant and 50
copies of TDESlidingMode, each with one random structural change inside its step (a parameter
scaled where the graph reads it, the control output scaled, shifted or sign-flipped after its tag,
a tagged quantity scaled); ``smcgen --model FILE inspect LAW --json`` runs on a cold cache (a new
cache folder, nothing in memory) and again on a warm one.  The exit status and every condition's
verdict must be the same, and no run may end in the internal-error status 70.  Every bundled law is compared
the same way in tests/test_analysis_fuzz_bundled.py (a file of its own, so that the test runners share the two halves).
"""
import contextlib
import io
import json
import random
import textwrap

import smcgen.core.analysis as analysis
from smcgen.cli import main

N_MUTATIONS = 50

MODEL = '''
import casadi as ca
from smcgen.core import Param, ParamSet, Plant, Signal, nonnegative, positive
from smcgen.core.symbolic import Vars
from smcgen.laws.tde_sliding_mode import TDESlidingMode

class DCMotor(Plant):
    """J dw/dt = K i - b w - T_load, i = (V - K w) / R."""
    name = "fuzz_motor"
    title = "DC motor"
    states = (Signal("theta", "rad", "angle"), Signal("omega", "rad/s", "speed"))
    x0 = (0.0, 0.0)
    inputs = (Signal("V", "V", "voltage"),)
    disturbances = (Signal("T_load", "N m", "load"),)
    d_nominal = (0.0,)
    outputs = (Signal("theta", "rad", "angle"),)
    params = ParamSet([Param("J", 2e-5, unit="kg m^2", doc="inertia", conditions=(positive(),)),
                       Param("b", 1e-5, unit="N m s", doc="friction", conditions=(nonnegative(),)),
                       Param("K", 0.03, unit="N m/A", doc="motor constant", conditions=(positive(),)),
                       Param("R", 1.2, unit="Ohm", doc="resistance", conditions=(positive(),))])

    def dynamics(self, x, u, d, th):
        return ca.vertcat(x.omega, (th.K * (u.V - th.K * x.omega) / th.R - th.b * x.omega - d.T_load) / th.J)


class Mutated(TDESlidingMode):
    """TDESlidingMode with one structural change (MUTATION) inside its step."""
    MUTATION = None

    def define(self, b):
        kind, what, k, _sw = self.MUTATION
        p0, tag0, out0 = b.p, b.tag, b.output
        if kind == "param":
            b.p = Vars({**{n: p0[n] for n in p0}, what: k * p0[what]})
        elif kind == "tag":
            b.tag = lambda name, value, *a, **kw: tag0(name, k * value if name == what else value, *a, **kw)
        elif kind in ("scale", "shift"):
            b.output = lambda name, value: out0(name, (k * value if kind == "scale" else value + k) if name == "V" else value)
        try:
            super().define(b)
        finally:
            b.p, b.tag, b.output = p0, tag0, out0


LAWS = []
for i, m in enumerate(MUTATIONS):
    cls = type(f"Mutated{i}", (Mutated,), {"MUTATION": m})
    LAWS.append(cls(1e-3, name=f"fuzz_{i:02d}", output="theta", order=2, control="V", unit="rad", switching=m[3],
                    gains={"chi": 1500.0, "lam": 20.0, "kappa": 200.0, "Delta": 0.5},
                    assume={"chi_plant": 1250.0, "G_tilde_max": 50.0, "s0": 20.0}))
'''


def mutations(n: int, seed: int = 21) -> list:
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        kind = rng.choice(["param", "param", "tag", "scale", "shift"])
        sw = rng.choice(["sat", "sign"])
        k = rng.choice([-1.0, 0.5, 2.0, 1.0 + 1e-6, 0.0])
        if kind == "param":
            out.append((kind, rng.choice(["chi", "lam", "kappa", "Delta"]), k, sw))
        elif kind == "tag":
            out.append((kind, rng.choice(["s", "sw", "G_hat", "u"]), k, sw))
        else:
            out.append((kind, "", k if kind == "scale" else rng.choice([0.1, -3.0]), sw))
    return out


def run_inspect(model: str, name: str) -> tuple[int, dict | None]:
    buf, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(err):
        code = main(["--model", model, "inspect", name, "--json"])
    try:
        return code, json.loads(buf.getvalue())
    except json.JSONDecodeError:
        return code, {"stderr": err.getvalue().strip()}


def verdict(info: dict | None) -> object:
    if not info or "conditions" not in info:
        return info
    def num(v):
        return v if v is None or isinstance(v, str) else repr(round(float(v), 9))  # repr: NaN compares equal to NaN

    return (info["all_required_pass"], [(c["name"], c["passed"], c["applies"], num(c["value"]), num(c["bound"]))
                                        for c in info["conditions"]])


def test_mutations_same_verdict_on_cold_and_warm_cache(tmp_path, monkeypatch):
    muts = mutations(N_MUTATIONS)
    model = tmp_path / "fuzz_model.py"
    model.write_text(f"MUTATIONS = {muts!r}\n" + textwrap.dedent(MODEL))
    cache = tmp_path / "cache"
    cache.mkdir(mode=0o700)
    monkeypatch.setenv("SMCGEN_CACHE", str(cache))
    analysis._CACHE.clear()
    cold = {f"fuzz_{i:02d}": run_inspect(str(model), f"fuzz_{i:02d}") for i in range(N_MUTATIONS)}
    analysis._CACHE.clear()  # nothing in memory: every derivation is read back from the disk cache
    warm = {k: run_inspect(str(model), k) for k in cold}
    codes = sorted({c for c, _ in cold.values()})
    assert 70 not in codes, {k: v for k, v in cold.items() if v[0] == 70}
    assert set(codes) <= {0, 1}, {k: v[1] for k, v in cold.items() if v[0] not in (0, 1)}
    assert {k: (c, verdict(i)) for k, (c, i) in cold.items()} == {k: (c, verdict(i)) for k, (c, i) in warm.items()}
    # the control output scaled by -1 or 0 after its tag: the plant does not receive the analysed control
    for k, (code, info) in cold.items():
        kind, _what, f, _sw = muts[int(k[-2:])]
        if kind == "scale" and f in (-1.0, 0.0):
            assert code == 1 and not info["analysis_applies"], (k, muts[int(k[-2:])])
    assert 0 in codes and 1 in codes  # some mutations are harmless (a factor 1 + 1e-6 on a gain), some are caught
