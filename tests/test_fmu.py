"""``smcgen fmu``: FMI 2.0 co-simulation units checked with FMPy.

* FMPy's validation of the unit (model description schema, variable names, model structure,
  start values, causality/variability, units) finds no problem;
* the unit stepped by FMPy in a closed loop with the Python plant (CasADi RK4) gives states and
  outputs bit-identical to the Python reference (double) on every verified scene of the README's
  motor (whole) and on the first SAMPLES samples of every verified scene of the three proposed laws
  (whole with SMCGEN_FMU_FULL=1) (a scene that builds the law with
  other structural options gets the unit of that law); the float unit's loop is bit-identical to the
  float C test driver's and within the law's float envelope (tests/test_c_float.py);
* a parameter set through FMI changes the outputs exactly as the same ``--set`` baked into the
  unit does;
* bad input (an unknown value reference, a step size other than Ts, a NaN input, a parameter
  breaking its condition) gets an FMI error status and a logged message, the process survives and
  the instance goes on.
"""
from __future__ import annotations

import os
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fmpy")

from fmpy.validation import validate_fmu  # noqa: E402

from smcgen.cli import main  # noqa: E402
from smcgen.cbuild.compiled import run_driver  # noqa: E402
from smcgen.fmu import FmuInstance, law_unit_files, run_fmu, write_fmu, write_unit  # noqa: E402
from smcgen.pipeline.registry import clear_user_modules, find_law, register_user_module  # noqa: E402
from smcgen.pipeline.verify import verify_pairs  # noqa: E402

from test_c_float import BOUNDS  # noqa: E402
from _readme import run_section, section  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MOTOR = ROOT / "examples" / "dc_motor.py"
LAWS = ("dc_motor_smc", "gtestd_tde_anngfoftsmc_mfipidc", "pda_afsta_fontsm", "fomr_fst_smc")
SAMPLES = 200  # per scene of the three papers' laws (the motor's scenes run whole: 1000 samples each)
# SMCGEN_FMU_FULL=1: every scene whole (minutes: 40000 samples per PDA scene, 750000 per GTESTD scene)
FULL = os.environ.get("SMCGEN_FMU_FULL") == "1"
FLOAT_SAMPLES = 1000


@pytest.fixture(scope="module", autouse=True)
def motor():
    clear_user_modules()
    register_user_module(MOTOR)
    yield
    clear_user_modules()


@pytest.fixture(scope="module")
def units(tmp_path_factory):
    """``{(law, precision): .fmu path}`` written by write_fmu (what ``smcgen fmu`` writes)."""
    out = tmp_path_factory.mktemp("fmu")
    cache = {}

    def get(key, precision="double"):
        if (key, precision) not in cache:
            cache[key, precision] = write_fmu(key, out / precision, precision).path
        return cache[key, precision]

    return get


def scene_loops(key, samples=SAMPLES):
    case, entry = find_law(key)
    for sc, k in verify_pairs(case, key):
        cl = sc.closed_loop(case, k)
        yield case, sc, (cl if samples is None else cl.truncated(samples))


@pytest.mark.parametrize("key", LAWS)
def test_model_description_validates(units, key):
    path = units(key)
    assert validate_fmu(str(path)) == []
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
    prefix = path.stem
    assert {"modelDescription.xml", f"binaries/linux64/{prefix}.so", f"sources/{prefix}.c", f"sources/{prefix}.h",
            f"sources/{prefix}_fmi2.c"} <= names


@pytest.mark.parametrize("key", LAWS)
def test_closed_loop_bit_identical_to_reference(units, key, tmp_path):
    n = 0
    for case, sc, cl in scene_loops(key, None if FULL or key == "dc_motor_smc" else SAMPLES):
        if sc.law_options.get(key):  # another build of the law: its own unit
            path = write_unit(*law_unit_files(case, cl.law), tmp_path / sc.key).path
        else:
            path = units(key)
        run = run_fmu(path, cl)
        ref = cl.run_reference()
        assert set(run.fmi_status) == {"OK"} and not run.log, (sc.key, run.log[:3])
        assert np.array_equal(run.result.out, ref.out), f"{key} on {sc.key}: outputs differ"
        assert np.array_equal(run.result.x, ref.x), f"{key} on {sc.key}: states differ"
        assert np.array_equal(run.result.y, ref.y)
        n += 1
    assert n >= 2


@pytest.mark.parametrize("key", LAWS)
def test_float_unit_is_the_float_c_within_its_envelope(units, key):
    case, sc, _ = next(scene_loops(key))
    cl = sc.closed_loop(case, key).truncated(FLOAT_SAMPLES)
    assert validate_fmu(str(units(key, "float"))) == []
    run = run_fmu(units(key, "float"), cl)
    drv = run_driver(cl, "float")
    assert set(run.fmi_status) == {"OK"}, run.log[:3]
    assert np.array_equal(run.result.out, drv.out) and np.array_equal(run.result.x, drv.x)
    ref = cl.run_reference()
    assert not np.array_equal(run.result.out, ref.out)  # float32 arithmetic indeed
    bound = BOUNDS.get(key, (None, 1e-3))[1]
    scale = np.max(np.abs(ref.x), axis=0)
    env = float(np.max(np.max(np.abs(run.result.x - ref.x), axis=0) / np.where(scale > 0, scale, 1.0)))
    assert env <= bound, f"{key}: float envelope {env:.3g} > {bound:.3g}"


def test_parameter_set_through_fmi_is_the_set_option(units, tmp_path):
    key = "dc_motor_smc"
    case, sc, cl = next(scene_loops(key))
    baked = write_fmu(key, tmp_path, sets={"lam": 25.0}).path
    a = run_fmu(baked, cl.replace(law_params={**cl.values, "lam": 25.0}))  # lam = 25 also set through FMI
    inst = FmuInstance(baked)
    try:
        assert inst.get(["lam"]) == [25.0]  # the start value is the --set value
    finally:
        inst.close()
    b = run_fmu(units(key), cl.replace(law_params={**cl.values, "lam": 25.0}))  # default unit, lam set through FMI
    c = run_fmu(units(key), cl)
    assert np.array_equal(a.result.out, b.result.out) and np.array_equal(a.result.x, b.result.x)
    assert not np.array_equal(b.result.out, c.result.out)
    ref = cl.replace(law_params={**cl.values, "lam": 25.0}).run_reference()
    assert np.array_equal(b.result.out, ref.out)


def _instance(path):
    inst = FmuInstance(path)
    inst.start()
    return inst


def test_bad_input_gets_fmi_error_and_a_message(units):
    path = units("dc_motor_smc")
    inst = _instance(path)
    try:
        ts = inst.ts
        assert inst.step(0.0) == "OK"
        # a step size other than Ts
        assert inst.step(ts, 2 * ts) == "ERROR"
        assert "communication step size" in inst.log[-1][2] and "violates step size = Ts" in inst.log[-1][2]
        # a NaN input: error status, named in the message, outputs held
        held = inst.get(["V", "s"])
        inst.set({"theta_ref": 1.0})
        inst.set({"theta": float("nan")})
        assert inst.step(ts) == "ERROR" and inst.status() == 1
        assert inst.log[-1][0] == "ERROR" and "input theta = nan is NaN or +/-Inf" in inst.log[-1][2]
        assert inst.get(["V", "s"]) == held
        # out of the accepted range: a warning, status 3
        inst.set({"theta": 1e3})
        assert inst.step(ts) == "WARNING" and inst.status() == 3
        assert "input theta = 1000 is outside its accepted range [-100, 100]" in inst.log[-1][2]
        # the instance goes on
        inst.set({"theta": 0.0})
        assert inst.step(ts) == "OK" and inst.status() == 0
        assert inst.get(["V"]) != held[:1]
        # a parameter breaking its condition (lam > 0), NaN, an output, an unknown value reference
        from fmpy.fmi1 import FMICallException
        for vr, v, text in ((inst.vr["lam"], -1.0, "parameter lam = -1 violates finite, lam > 0"),
                            (inst.vr["kappa"], float("nan"), "parameter kappa = nan violates finite"),
                            (inst.vr["V"], 1.0, "V (value reference 4) is an output"),
                            (9999, 1.0, "unknown value reference 9999")):
            with pytest.raises(FMICallException):
                inst.fmu.setReal([vr], [v])
            assert inst.log[-1][0] == "ERROR" and text in inst.log[-1][2], inst.log[-1]
        assert inst.get(["lam"]) == [20.0]
        with pytest.raises(FMICallException):
            inst.fmu.getReal([9999])
        assert "unknown value reference 9999" in inst.log[-1][2]
    finally:
        inst.close()


def test_unknown_parameter_name_and_precision_are_refused(capsys, tmp_path):
    rc = main(["--model", str(MOTOR), "fmu", "dc_motor_smc", "--set", "lamb=3", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and "lamb" in err and "did you mean 'lam'" in err and not list(tmp_path.iterdir())
    rc = main(["--model", str(MOTOR), "fmu", "dc_motor_smc", "--set", "lam=-1", "--out", str(tmp_path)])
    assert rc == 3 and "lam = -1" in capsys.readouterr().err
    rc = main(["--model", str(MOTOR), "fmu", "dc_motor_smc", "--out", str(tmp_path), "--json"])
    assert rc == 0 and (tmp_path / "dc_motor_smc.fmu").is_file()


def test_writing_twice_gives_the_same_bytes(units, tmp_path):
    first = units("dc_motor_smc").read_bytes()
    again = write_fmu("dc_motor_smc", tmp_path).path.read_bytes()
    assert first == again
    with zipfile.ZipFile(units("dc_motor_smc")) as zf:
        md = zf.read("modelDescription.xml").decode()
    assert 'stepSize="0.001"' in md and 'canHandleVariableCommunicationStepSize="false"' in md
    assert '<Option name="order" value="2"' in md and 'unit="N m/A"' not in md  # options recorded; law params only
    assert 'name="lam"' in md and 'start="20.0"' in md and 'min="-100.0" max="100.0"' in md


def test_docs_recipe_runs(tmp_path):
    """docs/fmu.md's recipe, verbatim: write, validate, drive the unit in FMPy, close the loop, rebuild from sources/."""
    shutil.copy(MOTOR, tmp_path / "dc_motor.py")
    out = run_section(section("Recipe: the README's motor law, in FMPy", ROOT / "docs" / "fmu.md"), tmp_path)
    assert len(out) == 5
    assert "bit-identical to the Python reference" in out["python closed_loop.py"].stdout
    assert (tmp_path / "dc_motor_smc.so").stat().st_size > 0


def test_params_file_sets_start_values_and_is_recorded(tmp_path):
    (tmp_path / "tuned.json").write_text('{"law": "dc_motor_smc", "parameters": {"lam": 22.0, "kappa": 190.0}, '
                                         '"tuning": {"cost": 0.0123, "scenes": ["dc_motor:step"], "seed": 3, "budget": 200}}')
    b = write_fmu("dc_motor_smc", tmp_path / "out", params=tmp_path / "tuned.json", sets={"kappa": 185.0})
    inst = FmuInstance(b.path)
    try:
        assert inst.get(["lam", "kappa", "chi"]) == [22.0, 185.0, 1500.0]
    finally:
        inst.close()
    with zipfile.ZipFile(b.path) as zf:
        md = zf.read("modelDescription.xml").decode()
        header = zf.read("sources/dc_motor_smc.h").decode()
    assert "tuned.json" in md and "kappa = 185.0" in md  # the header notes, in the model description
    assert "kappa = 185.0" in header


def test_output_folder_errors_are_usage_errors(capsys, tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    rc = main(["--model", str(MOTOR), "fmu", "dc_motor_smc", "--out", str(f)])
    assert rc == 2 and "is a file, not a folder" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["--model", str(MOTOR), "fmu", "dc_motor_smc", "--precision", "half"])
    assert exc.value.code == 2 and "invalid choice 'half'" in capsys.readouterr().err


def test_every_generated_law_has_a_valid_unit(tmp_path):
    """Every bundled law: the model description of its committed C validates, the FMI wrapper compiles
    warnings-as-errors against the committed header (the full build of every law: `smcgen fmu LAW`)."""
    from smcgen.cbuild.compiler import STRICT_FLAGS, compile_check
    from smcgen.codegen.fmu import fmu_sources
    from smcgen.pipeline.generate import generated_laws

    n = 0
    for case, entry in generated_laws():
        if case.key == "dc_motor":
            continue
        law = case.with_plant(entry.factory())
        committed = {fn: (ROOT / "generated" / case.key / fn).read_text() for fn in (f"{law.name}.h", f"{law.name}.c")}
        files = fmu_sources(law, committed)
        unit = tmp_path / law.name
        for name, text in files.items():
            (unit / name).parent.mkdir(parents=True, exist_ok=True)
            (unit / name).write_text(text)
        assert validate_fmu(str(unit)) == [], law.name
        wrapper = {f"{law.name}.h": committed[f"{law.name}.h"], f"{law.name}_fmi2.c": files[f"sources/{law.name}_fmi2.c"]}
        r = compile_check(wrapper, [*STRICT_FLAGS, "-fsyntax-only"])
        assert r.returncode == 0, (law.name, r.stderr[-2000:])
        n += 1
    assert n >= 18
