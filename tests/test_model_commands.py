"""With ``--model FILE``, ``verify all`` and ``bench`` mean the file's laws, and ``bench --law LAW``
limits every section to that law."""
import json

from smcgen.cli import main


def test_verify_all_with_a_model_verifies_the_files_laws_only(repo_root, capsys):
    dc = str(repo_root / "examples" / "dc_motor.py")
    assert main(["--model", dc, "verify", "all", "--horizon", "0.02", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {r["case"] for r in rows} == {"dc_motor"}
    assert sorted((r["scenario"], r["law"]) for r in rows) == [("sine", "dc_motor_smc"), ("step", "dc_motor_smc")]
    # a law of another case with --case is refused with one line naming both
    assert main(["--model", dc, "verify", "dc_motor_smc", "--case", "gtestd", "--horizon", "0.02"]) == 2
    err = capsys.readouterr().err
    assert "dc_motor_smc" in err and "'gtestd'" in err and len(err.strip().splitlines()) == 1


def test_bench_law_limits_every_section_to_the_law(repo_root, capsys):
    dc = str(repo_root / "examples" / "dc_motor.py")
    assert main(["--model", dc, "bench", "--law", "dc_motor_smc", "--sections", "laws,scaling,soe,closed_loop,sweep",
                 "--quick", "--no-python", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert "scaling_gl" not in res and "scaling_oustaloup" not in res and "soe" not in res  # operator rows: no law's
    assert res["soe_laws"] == []
    for section in ("laws", "closed_loop", "sweep"):
        assert [r["law"] for r in res[section]] == ["dc_motor_smc"], section
    # `run` times the bundled report; with --law it is refused, not run on other laws
    assert main(["--model", dc, "bench", "--law", "dc_motor_smc", "--sections", "run", "--quick"]) == 2
