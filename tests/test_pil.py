"""Processor-in-the-loop: the proposed laws' float C on QEMU's mps2-an386 (Cortex-M4F) against the host build.

Each proposed law runs N steps of its first verified scene's reference inputs on both builds; the
comparison must hold within the bound of smcgen.cbuild.pil (bit-identical except where newlib and
glibc round a libm result differently, proven by the replay, and then within the float build's
own rounding envelope or 64 ulps of each output's full scale).  The measured figures (instructions per step, stack high-water, sizes) must
be positive and within the Cortex-M4F budgets of smcgen.pipeline.resources.
"""
import json
import os
import shutil

import numpy as np
import pytest

from smcgen.cli import main
from smcgen.cbuild import pil
from smcgen.pil import law_inputs, pil_check
from smcgen.pipeline.generate import law_of, law_operations
from smcgen.pipeline.registry import find_law
from smcgen.pipeline.resources import BUDGETS
from smcgen.pipeline.verify import law_scene

LAWS = ["gtestd_tde_anngfoftsmc_mfipidc", "pda_afsta_fontsm", "fomr_fst_smc"]
N = 400
TOOLS = pytest.mark.skipif(shutil.which(pil.QEMU) is None or shutil.which(pil.TARGET_CC) is None,
                           reason=f"{pil.QEMU} or {pil.TARGET_CC} not installed (CI installs qemu-system-arm and "
                                  "gcc-arm-none-eabi: .ci/run)")


@pytest.fixture(scope="module")
def reports():
    return {k: pil_check(k, samples=N) for k in LAWS}


@TOOLS
@pytest.mark.parametrize("key", LAWS)
def test_pil_holds_within_bound(reports, key):
    r = reports[key]
    print(key, {n: (e["max_ulp"], round(e["max_fullscale_ulp"], 2)) for n, e in r["comparison"]["outputs"].items()})
    assert r["steps"] == N
    assert r["passed"], r["reasons"]
    c = r["comparison"]
    assert c["status_mismatches"] == 0 and c["non_ok_steps"] == 0
    for e in c["outputs"].values():
        assert e["float_envelope"] >= 0 and e["bound_abs"] > 0
        assert e["max_abs"] <= e["bound_abs"]
    if not c["bit_identical"]:
        d = r["diagnosis"]
        assert d["explained_by_libm"] and d["replay"]["all"]["argument_mismatches"] == 0
        assert d["first_difference"] is not None and d["first_difference"]["ulp"] <= pil.LIBM_ULP_BOUND
        assert all(e["max_ulp"] <= pil.LIBM_ULP_BOUND for e in d["probe"].values())
        assert set(d["necessary"]) <= set(d["traced"])


@TOOLS
@pytest.mark.parametrize("key", LAWS)
def test_pil_figures_are_plausible(reports, key):
    r = reports[key]
    n_ops, _ = law_operations(key)
    i = r["insns"]
    # every arithmetic operation costs at least one instruction; SysTick can count the largest step
    assert n_ops <= i["min"] <= i["mean"] <= i["max"] < pil.MAX_STEP_INSNS, (n_ops, i)
    # the painted stack saw at least the step's own static frame, and stays in the 2 KiB budget
    assert r["step_frame"] is not None and 0 < r["step_frame"] <= r["stack_bytes"] < BUDGETS["m4f_stack"], r["stack_bytes"]
    assert r["law_object"]["data"] == 0 and r["law_object"]["bss"] == 0
    assert r["image"]["text"] > r["law_object"]["text"] > 0
    assert r["image"]["bss"] > 0 and r["wall_target_s"] > 0
    # the share of a 168 MHz core and the instance's RAM (struct sizes of the M4F ABI)
    co, law = r["core"], law_of(key)
    assert co["mhz"] == 168 and co["Ts"] > 0
    assert co["share_max"] == pytest.approx(i["max"] / (168e6 * co["Ts"]), rel=1e-12)
    assert 0 < r["structs"]["params"] and 4 * law.nz <= r["structs"]["state"] < BUDGETS["m4f_state"]


# The proposed laws at their paper's Ts on a 168 MHz Cortex-M4F at one instruction per cycle, with
# the SOE fractional operator as the firmware option where the law has one (seed 001 also with its
# exponents fixed at generation, |s|^(3/2) = |s| sqrt|s| and one exp(0.95 log|e|): option powers = fixed):
# seed 000 within half of the core, seeds 001 and 002 within a tenth (docs/firmware.md).
FIRMWARE_PDA = {"powers": "fixed"}
FITS = [
    ("gtestd_tde_anngfoftsmc_mfipidc", "gtestd:case2_soe_inf", None, 0.5),
    ("fomr_fst_smc", None, None, 0.1),
    ("pda_afsta_fontsm", "pda:cos_T1_soe_win", FIRMWARE_PDA, 0.1),
]


@TOOLS
@pytest.mark.parametrize("key,scene,options,share", FITS)
def test_proposed_law_fits_the_core(reports, key, scene, options, share):
    r = reports[key] if scene is None else pil_check(key, scene, samples=200, options=options)
    assert r["passed"], r["reasons"]
    assert r["core"]["share_max"] <= share, (key, r["insns"], r["core"])


@TOOLS
def test_exp_log_and_fixed_powers_save_the_powf_calls_on_the_core():
    """The firmware readings of seed 001's three powers against newlib's powf on the same scene, the
    target still matching the host: exp_log (one logf per base, expf per power) at least 300 instructions
    per step fewer (measured: 2119 -> 1741 at most, 2000 steps), fixed (one logf and one expf of |e|,
    |s| sqrt|s|) at least 150 fewer again (measured: 1741 -> 1501)."""
    pw = pil_check("pda_afsta_fontsm", "pda:cos_T1_soe_win", samples=200)
    el = pil_check("pda_afsta_fontsm", "pda:cos_T1_soe_win", samples=200, options={"powers": "exp_log"})
    fx = pil_check("pda_afsta_fontsm", "pda:cos_T1_soe_win", samples=200, options={"powers": "fixed"})
    assert pw["passed"] and el["passed"] and fx["passed"], (pw["reasons"], el["reasons"], fx["reasons"])
    for what in ("max", "mean"):
        assert el["insns"][what] <= pw["insns"][what] - 300, (pw["insns"], el["insns"])
        assert fx["insns"][what] <= el["insns"][what] - 150, (el["insns"], fx["insns"])


@pytest.fixture(scope="module")
def pda_program():
    key = "pda_afsta_fontsm"
    case, _ = find_law(key)
    cl, W = law_inputs(case, law_scene(case, key), key, 200)
    return pil.law_program(cl.law, cl.values), W


@TOOLS
def test_one_ulp_input_corruption_is_a_mismatch(pda_program):
    """A 1-ulp change of one input at one step is seen from that step on, and the libm replay (the
    host computing with the target's libm results) no longer reproduces the target."""
    prog, W = pda_program
    W = W.astype(np.float32)
    no = len(prog.outputs)
    tb = pil.build_target(prog)
    fns = list(tb.libm)
    assert "powf" in fns
    tt = pil.build_target(prog, fns)
    rt = pil.run_target(tt.elf, W, no, traced=True)
    assert np.array_equal(rt.out.view("<u4"), pil.run_target(tb.elf, W, no).out.view("<u4"))  # tracing changes nothing
    exe, _ = pil.build_host(prog, fns, replaced=fns)
    good = pil.run_host(exe, W, no, replay=rt.trace)
    assert pil.compare(good, rt, prog.outputs)["bit_identical"] and good.replay_misses == 0
    bad = W.copy()
    bad[57, 0] = np.nextafter(bad[57, 0], np.float32(np.inf))
    rb = pil.run_host(exe, bad, no, replay=rt.trace)
    cmp = pil.compare(rb, rt, prog.outputs)
    assert not cmp["bit_identical"] and cmp["first_differing_step"] == 57  # the step of the change
    assert rb.replay_misses > 0
    ok, why = pil.verdict(cmp, None)
    assert not ok and why
    diag = {"explained_by_libm": False, "probe": {}}
    ok, why = pil.verdict(cmp, diag)
    assert not ok and any("not (only) libm" in w for w in why)


def _path_with(tmp_path, tools):
    d = tmp_path / "bin"
    d.mkdir()
    for t in tools:
        exe = shutil.which(t)
        if exe:
            os.symlink(exe, d / t)
    return str(d)


@pytest.mark.parametrize("keep, missing", [(("gcc", "arm-none-eabi-gcc"), "qemu-system-arm"),
                                           (("gcc", "qemu-system-arm"), "arm-none-eabi-gcc")])
def test_missing_tool_exits_4_naming_the_package(tmp_path, monkeypatch, capsys, keep, missing):
    monkeypatch.setenv("PATH", _path_with(tmp_path, keep))
    assert main(["pil", "pda_afsta_fontsm", "--samples", "10"]) == 4
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "not found: install the Debian package" in err, err
    if all(shutil.which(t, path=os.environ["PATH"]) for t in keep):
        assert f"{missing} not found" in err and pil.PACKAGES[missing] in err, err


def test_bad_arguments_are_one_line_errors(capsys):
    assert main(["pil", "pda_afsta_fontsm", "--samples", "0"]) == 2
    assert "--samples 0 violates samples >= 1" in capsys.readouterr().err
    assert main(["pil", "pda_afsta_fontsm", "--scene", "fomr:case1"]) == 2
    assert "is not part of it" in capsys.readouterr().err
    assert main(["pil", "pda_afsta_fontsm", "--option", "powers"]) == 2
    assert "--option 'powers': expected name=value" in capsys.readouterr().err


@TOOLS
def test_cli_json(capsys):
    assert main(["pil", "pda_afsta_fontsm", "--samples", "100", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["law"] == "pda_afsta_fontsm" and r["steps"] == 100 and r["passed"]
    assert set(r["comparison"]["outputs"]) == set(r["comparison"]["outputs"]) & {"u", "e", "s", "H_hat", "k1_hat", "k3_hat", "omega"}


def test_ulp_distance():
    one = np.float32(1.0)
    up = np.nextafter(one, np.float32(2.0))
    assert pil.ulp_distance(one, up) == 1
    assert pil.ulp_distance(-one, -up) == 1
    assert pil.ulp_distance(np.float32(0.0), np.float32(-0.0)) == 0
    tiny = np.float32(np.finfo(np.float32).smallest_subnormal)
    assert pil.ulp_distance(tiny, -tiny) == 2  # across zero
    assert pil.ulp_distance(np.float32("nan"), np.float32("nan")) == 0
    assert pil.ulp_distance(np.float32("nan"), one) == 1 << 32


@TOOLS
def test_pil_fails_a_float_build_unfit_for_the_loop(tmp_path, repo_root, capsys):
    """Target and host agree, but the float build's closed loop must also stay within the float bound
    (the pytest plugin's FLOAT_BOUND): here a bound of 1e-12, which the measured ~1e-5 exceeds."""
    from smcgen.pipeline.registry import clear_user_modules

    src = (repo_root / "examples" / "dc_motor.py").read_text()
    (tmp_path / "dc_tight.py").write_text(src.replace('TS = 1e-3', 'FLOAT_BOUND = {"dc_motor_smc": {"step": 1e-12}}\nTS = 1e-3'))
    clear_user_modules()
    try:
        rc = main(["--model", str(tmp_path / "dc_tight.py"), "pil", "dc_motor_smc", "--scene", "dc_motor:step", "--samples", "300",
                   "--json"])
        r = json.loads(capsys.readouterr().out)
        assert rc == 1 and not r["passed"]
        assert r["comparison"]["status_mismatches"] == 0 and r["float_closed_loop"]["bound"] == 1e-12
        assert 1e-7 < r["float_closed_loop"]["envelope"] < 1e-3
        assert any("the float build's closed loop leaves the double reference" in x and "> bound 1e-12" in x for x in r["reasons"])
        rc = main(["--model", str(tmp_path / "dc_tight.py"), "pil", "dc_motor_smc", "--scene", "dc_motor:sine", "--samples", "300"])
        out = capsys.readouterr().out
        assert rc == 0 and "state envelope" in out and "bound 0.001" in out and out.rstrip().endswith("PASS")  # default bound
    finally:
        clear_user_modules()
