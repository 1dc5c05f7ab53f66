"""Render C sources for laws and plants from their CasADi definitions (Jinja2 templates).

Each template receives one typed object built by :mod:`smcgen.codegen.spec` (``law``: a
:class:`~smcgen.codegen.spec.LawSpec`, ``plant``: a :class:`~smcgen.codegen.spec.PlantSpec`,
``cl``: a :class:`~smcgen.codegen.spec.LoopSpec`).  Output is deterministic: no timestamps, no
absolute paths, sorted iteration, ``\\n`` line ends, so generating twice gives byte-identical files
and ``generated/`` can be checked for staleness.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import jinja2

from smcgen.core.diskcache import umask_mode, write_atomic
from smcgen.core.law import Law
from smcgen.core.params import SmcgenError
from smcgen.core.plant import Plant

from smcgen.codegen import naming
from smcgen.codegen.c_printer import comment_safe  # noqa: F401  (part of this module's interface)
from smcgen.codegen.spec import (PAPER_DEFAULTS_DOC, RING_MIN, FileHeader, is_shift_register, law_prefix,  # noqa: F401
                                 law_spec, loop_spec, plant_spec, precision_notes, ring_slots)

__all__ = ["Generated", "OutputError", "PAPER_DEFAULTS_DOC", "RING_MIN", "TEMPLATES", "FileHeader", "closed_loop_source",
           "comment_safe", "environment", "is_shift_register", "law_prefix", "law_sources", "plant_sources", "precision_notes",
           "ring_slots", "write_files"]

TEMPLATES = Path(__file__).parent / "templates" / "c"


@functools.lru_cache(maxsize=None)
def environment() -> jinja2.Environment:
    """The Jinja2 environment of the C templates (strict: an undefined name is an error), made once per
    process (it keeps the compiled templates); its global ``names`` (:class:`smcgen.codegen.naming.Names`)
    spells every identifier.  A bare name is one of ``templates/c/``; a namespaced one
    (``bench/smcgen.c.jinja``, ``study/timing.c.jinja``) is found under ``templates/``."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader([str(TEMPLATES), str(TEMPLATES.parent)]),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.globals["names"] = naming.Names  # every identifier a template writes (smcgen.codegen.naming)
    return env


@dataclass
class Generated:
    """Generated files and the figures of the generated step.

    Attributes
    ----------
    files : dict
        ``{file name: text}``.
    n_operations : int
        Arithmetic operations per step.
    op_counts : dict
        Operations by name.
    ring_slots : tuple of str
        Slots laid out as ring buffers in the C state struct.
    n_loads : int
        State, input and parameter reads per step.
    n_stores : int
        State and output writes per step (a ring-buffer push counts 2 + head).
    """

    files: dict[str, str]
    n_operations: int
    op_counts: dict[str, int]
    ring_slots: tuple[str, ...] = ()
    n_loads: int = 0
    n_stores: int = 0


def law_sources(law: Law, precision: str = "double", notes: list[str] | None = None,
                defaults: Mapping[str, float] | None = None, ring_buffers: bool = True, loops: bool = True,
                defaults_doc: str | None = None) -> Generated:
    """``{prefix}.h`` and ``{prefix}.c`` for ``law``; ``defaults`` override the parameter defaults.

    ``defaults_doc`` says what ``<prefix>_params_default`` fills in (default: "the paper's parameter
    values" for a paper's law, "the defaults: the law's parameter values" otherwise), e.g. "the model
    file's default parameter values" for a user's law.

    Shift-register slots (``z_next = [v; z[0 : n-1]]``, detected structurally) become ring buffers
    in the C state struct unless ``ring_buffers=False``: a mirrored buffer of ``2 n`` reals and a
    head index, element ``j`` (``j`` samples older than the newest) at ``buf[head + j]``; a step
    writes the new value twice and moves the head, instead of copying ``n - 1`` values.  Only the
    memory layout changes: the arithmetic is CasADi's, operation for operation.  With ``loops``
    the multiply-accumulate chains over a history slot (the GL dot products) are printed as loops
    (:func:`smcgen.codegen.c_printer.print_function`), again with CasADi's operations in its order.

    Parameters
    ----------
    law : Law
        The law.
    precision : {"double", "float"}
        Real type of the C.
    notes : list of str, optional
        Extra header lines.
    defaults : mapping, optional
        Parameter defaults of ``<prefix>_params_default`` overriding the law's.
    ring_buffers, loops : bool, optional
        Memory layout and loop printing (see above).
    defaults_doc : str, optional
        What ``<prefix>_params_default`` fills in (see above).
    """
    spec, printed = law_spec(law, precision, notes, defaults, ring_buffers, loops, defaults_doc=defaults_doc)
    env = environment()
    files = {spec.names.header: env.get_template("law.h.jinja").render(law=spec),
             spec.names.source: env.get_template("law.c.jinja").render(law=spec)}
    n_stores = sum(len(v) for v in printed.stores.values()) + 2 * len(spec.rings)
    return Generated(files, printed.n_operations, printed.op_counts, tuple(sorted(r.slot for r in spec.rings)),
                     printed.n_loads, n_stores)


def plant_sources(plant: Plant, Ts: float, n_sub: int, precision: str = "double", file_prefix: str = "") -> Generated:
    """``{prefix}.h`` and ``{prefix}.c`` of the sampled plant (RK4 with ``n_sub`` sub-steps per ``Ts``).

    The functions and macros are prefixed ``<plant>_plant`` (:func:`smcgen.codegen.naming.plant_prefix`);
    ``file_prefix`` names the files (and the header the source includes) differently, e.g.
    ``example_plant`` for a stand-alone example.

    Parameters
    ----------
    plant : Plant
        The plant.
    Ts : float
        Sample time [s].
    n_sub : int
        RK4 sub-steps per sample.
    precision : {"double", "float"}
        Real type of the C.
    file_prefix : str, optional
        Base name of the two files (default: the plant's C prefix); a C identifier, else ``ValueError``.
    """
    spec = plant_spec(plant, Ts, n_sub, precision, file_prefix)
    env = environment()
    files = {spec.names.header: env.get_template("plant.h.jinja").render(plant=spec),
             spec.names.source: env.get_template("plant.c.jinja").render(plant=spec)}
    return Generated(files, spec.step.n_operations, spec.step.op_counts)


def closed_loop_source(law: Law, plant: Plant, exo_names: list[str], ring_buffers: bool = True, noise: bool = False) -> str:
    """The C driver running the whole sampled-data loop (law from its inputs' sources).

    ``noise``: the exogenous rows carry ``plant.ny`` more columns after ``exo_names``, added to the
    measurement before the law reads it (``y_k = h(x_k) + n_k``, :class:`smcgen.core.simulate.ClosedLoop`).

    Besides ``smcgen_closed_loop`` and ``smcgen_law_step`` it exports ``smcgen_state_size``,
    ``smcgen_law_init`` and ``smcgen_state_set`` / ``smcgen_state_get`` (the flat ``z`` of the
    Python reference to and from the struct, whose ring buffers are laid out differently).

    Parameters
    ----------
    law : Law
        The law.
    plant : Plant
        The plant.
    exo_names : list of str
        Law inputs fed from the exogenous signal array, in column order.
    ring_buffers : bool, optional
        Must match the :func:`law_sources` call the driver is compiled with.
    noise : bool, optional
        Add the measurement-noise columns to ``y`` (see above).
    """
    spec = loop_spec(law, plant, exo_names, ring_buffers, noise)
    return environment().get_template("closed_loop.c.jinja").render(cl=spec)


class OutputError(SmcgenError):
    """An output folder or file cannot be written (exit code 2: a usage or input error)."""

    exit_code = 2


def _why(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def write_files(files: Mapping[str, str | bytes], out_dir: str | Path) -> list[Path]:
    """Write ``{name: text}`` (ASCII text, or bytes as given) into ``out_dir`` (created if missing); unchanged
    files are not touched.

    Each file goes through :func:`smcgen.core.diskcache.write_atomic`: a new temporary name in
    ``out_dir`` (created exclusively), flushed to disk and renamed over its final name with the mode
    ``open()`` would give, so a file is either its old or its new content, never a truncated one (a
    full disk, a crash).  A folder that is a file, is read-only or is full raises
    :class:`OutputError` naming the path.

    Parameters
    ----------
    files : mapping
        ``{file name: content}``, written in sorted order.
    out_dir : str or Path
        The folder.

    Returns
    -------
    list of Path
        The paths of every file, written or unchanged.
    """
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError(f"output folder {out} is a file, not a folder; choose another --out") from None
    except OSError as exc:
        raise OutputError(f"cannot create output folder {out}: {_why(exc)}") from None
    if not out.is_dir():
        raise OutputError(f"output folder {out} is a file, not a folder; choose another --out")
    paths = []
    for name in sorted(files):
        p = out / name
        data = files[name] if isinstance(files[name], bytes) else files[name].encode("ascii")
        try:
            if p.is_file() and p.read_bytes() == data:
                paths.append(p)
                continue
        except OSError:
            pass  # unreadable: rewrite it
        try:
            write_atomic(p, data, mode=umask_mode(), durable=True)
        except OSError as exc:
            raise OutputError(f"cannot write {p}: {_why(exc)}") from None
        paths.append(p)
    return paths
