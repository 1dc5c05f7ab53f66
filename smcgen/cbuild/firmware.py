"""Test drivers around a law's generated C: replay / closed-loop / two-instance driver and fuzz harness.

* :func:`driver_sources` -- the law's sources plus ``driver.c`` (template ``replay.c.jinja``):
  replay of recorded inputs, two independent instances and, given a closed loop, the whole loop
  with the double plant;
* :func:`fuzz_source` -- the law's sources plus ``fuzz.c`` (template ``fuzz.c.jinja``): random and
  adversarial calls with varied parameter structs, checking the step contract after every call and
  the recovery after bursts (run under the sanitizers);
* :func:`prove_source` -- the law's sources plus ``prove.c`` (template ``prove.c.jinja``): the
  analysis driver Frama-C's EVA runs (every input over its accepted range, any number of steps).

Both take the law and its generated files (``{name: text}``, e.g. ``law_sources(law).files``), so
they work on any law; which files a case study commits is the pipeline's business
(:mod:`smcgen.pipeline.firmware`).
"""
from __future__ import annotations

from typing import Mapping

from smcgen.core.law import Law
from smcgen.core.simulate import ClosedLoop

from smcgen.codegen.generate import environment, plant_sources
from smcgen.codegen.spec import driver_spec, longest_memory

__all__ = [
    "FUZZ_CALLS", "PROVE_STEPS", "driver_sources", "fuzz_source", "longest_memory", "prove_source", "widening_hints"
]

FUZZ_CALLS = 100_000  # calls of one fuzz run (per law and precision)


def driver_sources(law: Law, law_files: Mapping[str, str], precision: str = "double",
                   closed_loop: ClosedLoop | None = None) -> dict[str, str]:
    """``law_files`` plus ``driver.c`` (replay, two instances and, given a ``ClosedLoop``, the closed
    loop with the double plant) for a shared library.

    Parameters
    ----------
    law : Law
        The law the files were generated from.
    law_files : mapping
        Its generated ``.h`` / ``.c`` in ``precision``.
    precision : {"double", "float"}
        Real type of the law's C.
    closed_loop : ClosedLoop, optional
        Adds ``smcgen_driver_closed_loop`` running this loop's structure (plant in double).
    """
    files = dict(law_files)
    cl = closed_loop
    if cl is not None:
        files.update(plant_sources(cl.plant, law.Ts, cl.n_sub, "double").files)
    drv = driver_spec(law, precision, "test driver", f"{law.title} driver", cl.plant if cl is not None else None,
                      list(cl.exo_names) if cl is not None else None)
    files["driver.c"] = environment().get_template("replay.c.jinja").render(drv=drv)
    return files


def fuzz_source(law: Law, law_files: Mapping[str, str], precision: str = "double", n_calls: int = FUZZ_CALLS) -> dict[str, str]:
    """``law_files`` plus ``fuzz.c``: ``n_calls`` random and adversarial steps in phases with varied
    parameter structs, contract checked after each (status, held state and outputs, finite state
    after OK), and bursts of huge and of extreme in-range inputs with the recovery measured.

    Parameters
    ----------
    law : Law
        The law the files were generated from.
    law_files : mapping
        Its generated ``.h`` / ``.c`` in ``precision``.
    precision : {"double", "float"}
        Real type of the law's C.
    n_calls : int, optional
        Steps of the run.
    """
    files = dict(law_files)
    drv = driver_spec(law, precision, "test driver", f"{law.title} fuzz", n_calls=n_calls)
    files["fuzz.c"] = environment().get_template("fuzz.c.jinja").render(drv=drv)
    return files


PROVE_STEPS = 2  # steps of the analysis driver analysed one by one before the widened loop


def widening_hints(precision: str = "double") -> list[str]:
    """The widening thresholds of the analysis driver's loop: +/- every power of ten up to 1e38, and
    for double every tenth one beyond, up to 1e300 (C literals, ascending).

    Parameters
    ----------
    precision : {"double", "float"}
        Real type of the law's C.
    """
    exps = list(range(1, 39)) + (list(range(40, 301, 10)) if precision == "double" else [])
    mags = [f"1e{k}" for k in exps]
    return [f"-{m}" for m in reversed(mags)] + mags


def prove_source(law: Law, law_files: Mapping[str, str], precision: str = "double", steps: int = PROVE_STEPS) -> dict[str, str]:
    """``law_files`` plus ``prove.c``: the analysis driver of Frama-C's EVA for ``law``.

    The driver fills the parameters with ``<prefix>_params_default``, starts from ``<prefix>_init``
    and calls ``<prefix>_step`` with every input set to its whole accepted range
    (``Frama_C_double_interval`` / ``Frama_C_float_interval`` over ``p.in_min`` .. ``p.in_max``):
    ``steps`` steps one by one, then a loop of any number of steps, which EVA widens until the state
    is stable, so the analysis covers every sequence of in-range inputs.

    Parameters
    ----------
    law : Law
        The law the files were generated from.
    law_files : mapping
        Its generated ``.h`` / ``.c`` in ``precision``.
    precision : {"double", "float"}
        Real type of the law's C.
    steps : int, optional
        Steps analysed one by one before the widened loop.
    """
    files = dict(law_files)
    drv = driver_spec(law, precision, "analysis driver", f"{law.title} EVA driver")
    files["prove.c"] = environment().get_template("prove.c.jinja").render(drv=drv, steps=int(steps),
                                                                          hints=widening_hints(precision))
    return files
