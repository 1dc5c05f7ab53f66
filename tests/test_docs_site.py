"""The README is the newcomer's page (at most about 250 lines, every link resolves, its own-plant
commands run verbatim); the rest of the documentation is the Sphinx site under docs/, whose pages
the tests of the moved blocks read (tests/_readme.py)."""
import itertools
import re
import shutil
from pathlib import Path

import _readme

ROOT = Path(__file__).resolve().parents[1]


def test_readme_is_short_and_links_resolve():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 250
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text)
    assert len(links) >= 12 and [x for x in links if not (ROOT / x).exists()] == []
    for page in ("tutorial", "own-plant", "pytest", "parameter-files", "tuning", "firmware-pil", "performance",
                 "results-gtestd", "results-pda", "results-fomr"):
        assert f"docs/{page}.md" in text and (ROOT / "docs" / f"{page}.md").exists()


def test_site_index_lists_every_page():
    index = (ROOT / "docs" / "index.md").read_text()
    listed = set(re.findall(r"^([a-z0-9-]+)$", index, re.M))
    pages = {p.stem for p in (ROOT / "docs").glob("*.md")} - {"index"}
    assert listed - pages == set()  # no entry without its page
    assert ":glob:" in index and "\n*\n" in index  # pages added later (fmu, notebook, ...) are in the site too


def test_moved_sections_are_found_where_they_moved():
    assert _readme.section("Adding your own plant").startswith("\n# Adding your own plant")
    assert "### " not in _readme.section("Testing your model with pytest")
    assert "## What smcgen reads from your file" in _readme.section("Adding your own plant")
    assert _readme.section("Tuning gains").startswith("\n# Tuning gains (`smcgen tune`)")


def test_readme_own_plant_in_short_runs_verbatim(tmp_path):
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    out = _readme.run_section(_readme.section("Your own plant, in short"), tmp_path)
    assert len(out) == 4
    inspect_plant = next(r for c, r in out.items() if "inspect thermal_chain" in c)
    assert "relative degrees alpha = [3]" in inspect_plant.stdout
    plugin = next(r for c, r in out.items() if "pytest" in c)
    assert "7 passed" in plugin.stdout, plugin.stdout
    verify = next(r for c, r in out.items() if " verify " in c)
    assert "bit-identical True" in verify.stdout


def test_own_scene_with_a_disturbance_runs_verbatim(tmp_path):
    import numpy as np

    shutil.copy(ROOT / "examples" / "dc_motor.py", tmp_path / "dc_motor.py")
    out = _readme.run_section(_readme.section("Your own scenes"), tmp_path)
    assert "dc_motor_hold:hold" in out["smcgen --model dc_motor_hold.py list"].stdout
    assert "bit-identical True" in out["smcgen --model dc_motor_hold.py verify dc_motor_smc"].stdout
    data = np.genfromtxt(tmp_path / "hold" / "hold_dc_motor_smc.csv", delimiter=",", names=True)
    import sys

    sys.path.insert(0, str(tmp_path))
    try:
        from smcgen.pipeline.user import load_case

        case = load_case(tmp_path / "dc_motor_hold.py")
        cl = case.scenario("hold").closed_loop(case, "dc_motor_smc")
        no_load = cl.replace(dist=np.zeros((cl.N, 1))).run_reference()
    finally:
        sys.path.remove(str(tmp_path))
    shift = data["e"] - no_load["e"]
    assert np.all(shift[data["t"] < 0.2] == 0.0) and 1e-4 < np.max(np.abs(shift)) < 1e-3  # the load, from 0.2 s
    assert abs(data["e"][-1]) < 1e-3 and abs(shift[-1]) < 0.2 * np.max(np.abs(shift))  # taken up again


def test_readme_install_time_is_the_measured_one():
    import json

    run = json.loads((ROOT / "benchmarks" / "results.json").read_text())["run_wall"]
    text = " ".join((ROOT / "README.md").read_text().split())
    assert f"The install `pip install -e .` into a fresh virtual environment took {run['install_s']:.0f} s in that run" in text
    assert f"it took {run['cold_cache_s']:.0f} s with an empty cache and {run['warm_cache_s']:.1f} s when run again" in text
    assert "the install about 30 s" not in text


def test_readme_fits_table_is_the_firmware_pages():
    """The README's firmware-fit rows are rows of docs/firmware.md's table (where they are measured), and every
    proposed law the PIL test checks has a fitting row there."""
    from test_pil import FITS

    def table(text):
        lines = text.splitlines()
        start = next(i for i, line in enumerate(lines) if line.startswith("| law | operator | scene |"))
        return list(itertools.takewhile(lambda line: line.startswith("|"), lines[start:]))

    readme = table((ROOT / "README.md").read_text())
    page = table((ROOT / "docs" / "firmware.md").read_text())
    assert readme[:2] == page[:2] and len(readme) >= 5
    assert [row for row in readme if row not in page] == []
    laws = {(p.values[0] if hasattr(p, "values") else p[0]) for p in FITS}
    fitting = {row.split("|")[1].strip().split(" ")[0].rstrip(",") for row in readme if "**yes**" in row}
    assert laws <= fitting, laws - fitting
