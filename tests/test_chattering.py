"""The chattering table: its metrics on signals with known answers, and one explicit/implicit pair."""
import numpy as np
import pytest

from smcgen.pipeline.chattering import chattering_metrics, chattering_rows, chattering_table


def test_metrics_on_known_signals():
    Ts, N = 1e-3, 4000
    t = Ts * np.arange(N)
    alt = np.where(np.arange(N) % 2 == 0, 1.0, -1.0)  # switches every sample: all power at Nyquist
    m = chattering_metrics(alt, 0.5 * alt, alt, Ts)
    assert m["mean_du"] == 2.0 and m["hf_share"] == pytest.approx(1.0) and m["band"] == 0.5 and m["rms_e"] == 1.0
    slow = np.sin(2 * np.pi * 1.0 * t)  # 1 Hz, far below a tenth of Nyquist (50 Hz)
    m = chattering_metrics(slow, slow, slow, Ts)
    assert m["hf_share"] < 1e-6 and m["mean_du"] == pytest.approx(np.mean(np.abs(np.diff(slow[N // 2:]))))
    # only the last half counts
    step = np.concatenate([np.zeros(N // 2), np.ones(N // 2)])
    assert chattering_metrics(alt * (1 - step), step, step, Ts)["mean_du"] == 0.0


def test_motor_pair_rows_and_notes():
    from pathlib import Path

    from smcgen.pipeline.user import load_case

    case = load_case(Path(__file__).resolve().parents[1] / "examples" / "dc_motor.py")
    rows = chattering_rows({case.key: case}, factors=(1, 5))
    assert [(r["scene"], r["factor"]) for r in rows] == [("step", 1), ("step", 5), ("sine", 1), ("sine", 5)]
    for r in rows:
        assert r["implicit"]["Ts"] == pytest.approx(r["factor"] * 1e-3)
        assert r["explicit"]["status"] == 0 and r["implicit"]["status"] == 0
    # at 5 Ts the explicit boundary layer (kappa Ts / Delta = 2) is at its sampled stability limit; the implicit one is not
    five = [r for r in rows if r["factor"] == 5]
    assert all(r["explicit"]["mean_du"] > 10 * r["implicit"]["mean_du"] for r in five)
    assert all(r["implicit"]["rms_e"] < r["explicit"]["rms_e"] for r in five)
    tab = chattering_table(rows)
    assert len(tab.rows) == 4
    assert any("dc_motor:step dc_motor_smc (V) at 0.001 s misses the goal" in n for n in tab.notes)  # equal at Ts: explained


def test_float_rows_of_the_motor():
    from pathlib import Path

    from smcgen.pipeline.chattering import float_rows, float_table
    from smcgen.pipeline.user import load_case

    case = load_case(Path(__file__).resolve().parents[1] / "examples" / "dc_motor.py")
    rows = float_rows({case.key: case}, samples=2000)
    assert [r["law"] for r in rows] == ["dc_motor_smc"]  # one row per law (its first scene)
    for d in ("explicit", "implicit"):
        env = rows[0][d]
        assert env["compared_samples"] == env["samples"] > 0 and 0 < env["envelope"] <= env["bound"] and env["passed"]
    assert float_table(rows).rows[0][1] == "dc_motor_smc"


def test_report_writes_both_tables(tmp_path):
    from pathlib import Path

    from smcgen.pipeline.chattering import chattering_report
    from smcgen.pipeline.user import load_case

    case = load_case(Path(__file__).resolve().parents[1] / "examples" / "dc_motor.py")
    said = []
    md = chattering_report({case.key: case}, tmp_path, say=said.append, factors=(1,))
    assert md[0] == "## Explicit vs implicit switching" and "dc_motor_smc" in md[2]
    files = sorted(p.name for p in (tmp_path / "chattering").iterdir())
    assert any(f.startswith("chattering.") for f in files) and any(f.startswith("chattering_float.") for f in files), files
    assert len(said) == 2
