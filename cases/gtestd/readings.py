"""Readings of the adaptive network of seed 000 (Eqs. 42-48, Table 2), run in closed loop
(docs/equations.md#s000-rbf-readings).

The printed network lost its signs and bars (docs/equations.md#s000-rbf, #s000-bspline-norm,
#s000-rbf-centres), so the proposed law exposes every reading as a structural option of
:class:`smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc.TDEANNGFOFTSMCMFIPIDC` (``centres``, ``widths``,
``bspline_norm``, ``adaptation``, ``W0``, ``input_scale``) or a parameter (``varsigma``).
:data:`NETWORK_READINGS` is the one list of the readings tried; :func:`network_reading_rows` runs
each of them on Case II and Case III with the generated C closed loop and measures what the
network does: the range of g0_hat, the TDE error |G_tilde| it is meant to bound (Assumption 5,
g0_hat >= |G_tilde|), the reaching condition |G_tilde| < kappa/eta + g0_hat, and the MAE.

The whole list costs about a minute of compiled loops (30 readings x 2 scenes x 750 000 samples),
too much for ``smcgen run``; the rows are committed in ``network_readings.json`` next to this module
and the report reads them from there.  Reproduce (2-core x86_64, shared: about 2 minutes)::

    python -m smcgen.cases.gtestd network-readings

``tests/test_gtestd_readings.py`` recomputes a subset and compares it with the file.
"""
from __future__ import annotations

import argparse
import json
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from smcgen.laws.gtestd.analysis import tde_error
from smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc import CENTRES, CENTRES_COLUMNWISE, WIDTHS

from smcgen.core.reproduce import Reproduction, host_record, nudge, record_in_file, write_json
from smcgen.core.tables import Table, fmt
from smcgen.cbuild.compiled import run_c
from smcgen.pipeline.registry import get_case

__all__ = ["CENTRES_PM", "TARGET_RANGE", "NetworkReading", "SUBSET", "reading", "scene_metrics",
           "network_reading_rows", "load_rows", "load_reproduction", "subset_figures", "committed_subset",
           "measure_tolerance", "network_readings_table", "notes", "markdown", "write_rows", "main"]

RESULT_FILE = Path(__file__).with_name("network_readings.json")
COMMAND = "python -m smcgen.cases.gtestd network-readings"
PROPOSED = "gtestd_tde_anngfoftsmc_mfipidc"

# Sign patterns of the centres (the printed 16 numbers carry no sign): the repeated magnitudes read
# as +/- pairs, the e_dot row negative, and +/- pairs of the column-wise reading.  Not from paper.
CENTRES_PM = CENTRES * np.array([[1, -1, 1, 1, 1, -1, 1, -1], [1, -1, 1, 1, 1, -1, -1, -1]])
CENTRES_ROW2_NEGATIVE = CENTRES * np.array([[1] * 8, [-1] * 8])
CENTRES_COLUMNWISE_PM = CENTRES_COLUMNWISE * np.array([[1, 1, 1, 1, -1, 1, 1, -1], [1, 1, -1, -1, -1, -1, 1, -1]])
TARGET_RANGE = (1410.5, 256.8)  # K, K/s: range of T1* over 0-15 s and max |dT1*/dt| + margin, for input_scale


@dataclass(frozen=True)
class NetworkReading:
    """One reading of Eqs. (42)-(48): structural options and parameter overrides of the proposed law.

    Parameters
    ----------
    key : str
        Short row id (``R0`` is the default law).
    label : str
        What the reading changes, in words.
    options : dict
        Structural options of :class:`~smcgen.laws.gtestd.tde_anngfoftsmc_mfipidc.TDEANNGFOFTSMCMFIPIDC`.
    params : dict
        Parameter overrides (``varsigma``, ``kappa``).
    """

    key: str
    label: str
    options: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)

    def loop(self, case, scene: str):
        """The closed loop of ``case``'s scene ``scene`` with the proposed law under this reading."""
        sc = case.scenario(scene)
        law = case.entry(PROPOSED).factory(**self.options)
        cl = sc.make(law)
        return cl.replace(law_params=self.params) if self.params else cl


def _r(key, label, options=None, **params):
    return NetworkReading(key, label, dict(options or {}), dict(params))


NETWORK_READINGS: list[NetworkReading] = [
    _r("R0", "default: o row-wise, h as printed, 4h^2, dW = varsigma eta H |s|, W0 = 0, varsigma = 0.6"),
    _r("R1", "adaptation off (varsigma = 1e-12)", varsigma=1e-12),
    _r("R2", "varsigma = 6", varsigma=6.0),
    _r("R3", "varsigma = 60", varsigma=60.0),
    _r("R4", "varsigma = 600", varsigma=600.0),
    _r("R5", "varsigma = 6e3", varsigma=6e3),
    _r("R6", "varsigma = 6e4", varsigma=6e4),
    _r("R27", "varsigma = 6e5", varsigma=6e5),
    _r("R7", "varsigma = 1e6 (a lost '10^6')", varsigma=1e6),
    _r("R28", "varsigma = 6e6", varsigma=6e6),
    _r("R8", "varsigma = 1e-6 (a lost minus in '10^6')", varsigma=1e-6),
    _r("R9", "normaliser 4h^3", {"bspline_norm": "h3"}),
    _r("R10", "centres column-wise", {"centres": CENTRES_COLUMNWISE}),
    _r("R11", "centres row-wise, repeated magnitudes as +/- pairs", {"centres": CENTRES_PM}),
    _r("R12", "centres row-wise, e_dot row negative", {"centres": CENTRES_ROW2_NEGATIVE}),
    _r("R13", "centres column-wise, +/- pairs", {"centres": CENTRES_COLUMNWISE_PM}),
    _r("R14", "widths h^2", {"widths": WIDTHS**2}),
    _r("R15", "widths h^2, normaliser 4h^3", {"widths": WIDTHS**2, "bspline_norm": "h3"}),
    _r("R16", "dW = varsigma H |s| / eta", {"adaptation": "abs_s_over_eta"}),
    _r("R17", "dW = varsigma eta H s (signed s)", {"adaptation": "eta_s"}),
    _r("R18", "inputs scaled by the target's range (1410.5 K, 256.8 K/s)", {"input_scale": TARGET_RANGE}),
    _r("R19", "e_dot / 100 only", {"input_scale": (1.0, 100.0)}),
    _r("R20", "inputs scaled, dW = varsigma H |s| / eta", {"input_scale": TARGET_RANGE, "adaptation": "abs_s_over_eta"}),
    _r("R21", "inputs scaled, widths h^2, dW = varsigma H |s| / eta",
       {"input_scale": TARGET_RANGE, "adaptation": "abs_s_over_eta", "widths": WIDTHS**2}),
    _r("R22", "W0 = 1", {"W0": 1.0}),
    _r("R23", "W0 = 100", {"W0": 100.0}),
    _r("R24", "W0 = 1000", {"W0": 1000.0}),
    _r("R25", "inputs scaled, W0 = 100", {"input_scale": TARGET_RANGE, "W0": 100.0}),
    _r("R26", "inputs scaled, varsigma = 1e4", {"input_scale": TARGET_RANGE}, varsigma=1e4),
    _r("R29", "reference: network off (varsigma = 1e-12) and kappa = 500 (kappa/eta = 25 000)", varsigma=1e-12, kappa=500.0),
]
SCENES = ("case2", "case3")
SUBSET = ("R0", "R9", "R23")  # recomputed by the test: the default, a normaliser reading, a W0 reading


def reading(key: str) -> NetworkReading:
    """The network reading called ``key`` (KeyError naming the known ones otherwise)."""
    for r in NETWORK_READINGS:
        if r.key == key:
            return r
    raise KeyError(f"network reading {key!r} is not in NETWORK_READINGS ({', '.join(r.key for r in NETWORK_READINGS)})")


def scene_metrics(r, kappa_over_eta: float, chi: float, Ts: float) -> dict:
    """What the network does along one run.

    Returns ``{"diverged": True, "t_div": t}`` (first sample with |e| >= 1e3 K), or the MAE [K],
    g0_hat min / max / 99th percentile [K/s], the 99th percentile of |G_tilde| [K/s]
    (:func:`tde_error`), the share of samples with
    g0_hat >= |G_tilde| (Assumption 5), the share with |G_tilde| < kappa/eta + g0_hat (reaching
    condition of Eq. 55) and the range of alpha [rad].
    """
    e = r["e"]
    if r.diverged() or not np.all(np.abs(e) < 1e4):
        bad = np.flatnonzero(~(np.abs(e) < 1e3))
        return {"diverged": True, "t_div": float(r.t[bad[0]]) if bad.size else float("nan")}
    g = r["g0_hat"]
    Gt = np.abs(tde_error(r, chi, Ts))
    gk = g[: Gt.size]
    return {"diverged": False, "mae": float(np.mean(np.abs(e))), "g0_min": float(np.min(g)), "g0_max": float(np.max(g)),
            "g0_p99": float(np.percentile(g, 99)), "Gt_p99": float(np.percentile(Gt, 99)),
            "frac_g0_bounds": float(np.mean(gk >= Gt)), "frac_reaching": float(np.mean(Gt < kappa_over_eta + gk)),
            "alpha_min": float(np.min(r["alpha"])), "alpha_max": float(np.max(r["alpha"]))}


def network_reading_rows(case, readings=None, workers: int = 1) -> list[dict]:
    """Run every reading (default :data:`NETWORK_READINGS`) on Case II and Case III (generated C loops).

    Parameters
    ----------
    case : smcgen.core.case.CaseStudy
        The seed-000 case study (scenes ``case2``, ``case3``, law ``gtestd_tde_anngfoftsmc_mfipidc``).
    readings : list of NetworkReading, optional
        The readings to run.
    workers : int
        Compiled loops run in parallel threads (ctypes releases the GIL).

    Returns
    -------
    list of dict
        ``{"key", "label", "case2": scene_metrics, "case3": scene_metrics}`` per reading, in order.
    """
    readings = NETWORK_READINGS if readings is None else readings

    def one(rd):
        out = {"key": rd.key, "label": rd.label}
        for sc in SCENES:
            cl = rd.loop(case, sc)
            v = cl.values
            out[sc] = scene_metrics(run_c(cl), v["kappa"] / v["eta"], v["chi"], cl.law.Ts)
        return out

    if workers <= 1:
        return [one(rd) for rd in readings]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(one, readings))


def load_rows(path: Path = RESULT_FILE) -> list[dict]:
    """The committed rows (``network_readings.json``); see the module docstring for how they are made."""
    return json.loads(Path(path).read_text())["rows"]


def load_reproduction(path: Path = RESULT_FILE) -> Reproduction:
    """The measured tolerances of the file's :data:`SUBSET` figures (key ``reproduction``; :func:`measure_tolerance`)."""
    doc = json.loads(Path(path).read_text())
    if "reproduction" not in doc:
        raise KeyError(f"{path} records no measured tolerance; run `{COMMAND} --measure-tolerance`")
    return Reproduction.from_json(doc["reproduction"])


def subset_figures(perturb: int = 0, keys: tuple | list = SUBSET) -> dict:
    """The rows of ``keys`` recomputed, as ``{key: {"case2": metrics, "case3": metrics}}``.

    Parameters
    ----------
    perturb : int
        Ulps by which the switching gain kappa of each reading is nudged (0: as committed), for
        :func:`smcgen.core.reproduce.measure`.
    keys : tuple or list of str
        The readings.

    Returns
    -------
    dict
        The figures, as :func:`committed_subset` gives the stored ones.
    """
    case = get_case("gtestd")
    rds = []
    for k in keys:
        rd = reading(k)
        if perturb:
            kappa = rd.loop(case, SCENES[0]).values["kappa"]
            rd = NetworkReading(rd.key, rd.label, rd.options, {**rd.params, "kappa": nudge(kappa, perturb)})
        rds.append(rd)
    return {r["key"]: {sc: r[sc] for sc in SCENES} for r in network_reading_rows(case, rds, workers=2)}


def committed_subset(rows: list[dict], keys: tuple = SUBSET) -> dict:
    """The stored figures of ``keys`` in the form of :func:`subset_figures`."""
    by = {r["key"]: r for r in rows}
    return {k: {sc: by[k][sc] for sc in SCENES} for k in keys}


def measure_tolerance(path: Path = RESULT_FILE, keys: tuple | None = None) -> Reproduction:
    """Measure the tolerance of the rows' figures across code paths and record it in the file.

    Parameters
    ----------
    path : Path
        The result file; its rows are kept, ``reproduction`` is written (and ``computed_on`` if missing).
    keys : tuple of str, optional
        The readings measured (default every row: the README quotes each figure with its stable digits).

    Returns
    -------
    Reproduction
        The record.
    """
    doc = json.loads(Path(path).read_text())
    keys = tuple(r["key"] for r in doc["rows"]) if keys is None else tuple(keys)
    return record_in_file(path, "smcgen.cases.gtestd.readings:subset_figures", {"keys": list(keys)},
                          committed_subset(doc["rows"], keys), "the switching gain kappa")


def _cell(m: dict, key: str, digits: int = 4, rec: Reproduction | None = None, path: str = "") -> str:
    if m["diverged"]:
        return f"diverged at {fmt(m['t_div'], rec.digits(path + '.t_div', 3) if rec else 3)} s"
    return fmt(m[key], rec.digits(f"{path}.{key}", digits) if rec else digits)


def _reproduction_or_none() -> Reproduction | None:
    try:
        return load_reproduction()
    except KeyError:
        return None


def network_readings_table(rows: list[dict], rec: Reproduction | None = None) -> Table:
    """The rows as the report's table ``gtestd_network_readings``.

    Each figure is quoted with the digits that every measured code path and nudge leaves unchanged
    (``rec``, default the file's own record; :meth:`smcgen.core.reproduce.Reproduction.digits`).
    """
    rec = _reproduction_or_none() if rec is None else rec
    t = Table("gtestd_network_readings",
              "Readings of the adaptive network (Eqs. 42-48): what g0_hat does and what the MAE does (generated C loops)",
              ["reading", "what it changes", "g0_hat min / max / p99 [K/s]", "p99 |G_tilde| [K/s]",
               "share g0_hat >= |G_tilde|", "share |G_tilde| < kappa/eta + g0_hat", "MAE Case II [K]", "MAE Case III [K]"])
    for r in rows:
        a, b = r["case2"], r["case3"]
        p2, p3 = f"{r['key']}.case2", f"{r['key']}.case3"
        g = "-" if a["diverged"] else " / ".join(_cell(a, k, 4, rec, p2) for k in ("g0_min", "g0_max", "g0_p99"))
        t.rows.append([r["key"], r["label"], g, _cell(a, "Gt_p99", 4, rec, p2), _cell(a, "frac_g0_bounds", 2, rec, p2),
                       _cell(a, "frac_reaching", 2, rec, p2), _cell(a, "mae", 4, rec, p2), _cell(b, "mae", 4, rec, p3)])
    t.notes.extend(notes(rows))
    return t


def notes(rows: list[dict]) -> list[str]:
    """What the rows show, with the figures taken from the rows."""
    by = {r["key"]: r for r in rows}
    known = {rd.key: rd for rd in NETWORK_READINGS}
    ok = [r for r in rows if not r["case2"]["diverged"] and "kappa" not in getattr(known.get(r["key"]), "params", {})]
    flat = [r["case2"]["mae"] for r in ok if r["case2"]["g0_max"] <= 1.1e3]
    big = [r for r in ok if r["case2"]["g0_max"] > 1.1e3]
    best = max(ok, key=lambda r: r["case2"]["frac_g0_bounds"])
    out = ["Case II columns unless marked. G_tilde_k = (T1(k+1) - T1(k))/Ts - chi alpha(k) - G_hat(k) (the sample's own lumped term "
           "minus the TDE estimate); Assumption 5 of the proof needs g0_hat >= |G_tilde|, the reaching condition (Eq. 55) "
           "|G_tilde| < kappa/eta + g0_hat."]
    if flat and "R0" in by and "R1" in by:
        out.append(
            "What the headline MAE (R0: {:.4g} K vs the paper's 0.0812 K) validates: the surface (Eq. 30), the TDE (chi = -2000, "
            "nu = 0.01 s) and the switching gain kappa/eta = 2500 K/s -- not Eqs. (42)-(48). With the network off (R1) the MAE is "
            "{:.4g} K; over every reading with g0_hat <= 1.1e3 K/s it stays within {:.4g}-{:.4g} K{}.".format(
                by["R0"]["case2"]["mae"], by["R1"]["case2"]["mae"], min(flat), max(flat),
                f", while kappa = 500 instead of 50 (R29) gives {by['R29']['case2']['mae']:.4g} K" if "R29" in by else ""))
    out.append(
        "No reading makes g0_hat reach the TDE error in a useful way: with |chi| = 2000 >> |dTdot1/dalpha| <= 57 the TDE error is "
        "the controller's own change of alpha over nu, and alpha contains g0_hat sign(s)/chi, so raising g0_hat raises |G_tilde|. "
        "The readings that lift g0_hat above 1.1e3 K/s ({}) use values the paper does not print, and g0_hat >= |G_tilde| holds on at "
        "most {:.0%} of the samples ({}).".format(", ".join(r["key"] for r in big) or "none", best["case2"]["frac_g0_bounds"], best["key"]))
    out.append(f"Committed result file cases/gtestd/{RESULT_FILE.name}; reproduce with `{COMMAND}` (about 2 minutes on 2 cores).")
    return out


def markdown(rows: list[dict], rec: Reproduction | None = None) -> str:
    """The README's table (the same rows, columns and stable digits as :func:`network_readings_table`, without title and notes)."""
    t = network_readings_table(rows, rec)
    t.notes = []
    return "\n".join(t.markdown().splitlines()[2:]) + "\n"


def write_rows(rows: list[dict], path: Path = RESULT_FILE) -> None:
    """Write ``rows`` of :func:`network_reading_rows` as the result file."""
    write_json({"command": COMMAND, "scenes": list(SCENES), "computed_on": host_record(), "rows": rows}, path)


def main(case, argv=None) -> int:
    """``python -m smcgen.cases.gtestd network-readings [--out FILE] [--workers N]``."""
    ap = argparse.ArgumentParser(prog=COMMAND, description="Run every network reading of seed 000 and write the result file.")
    ap.add_argument("--out", type=Path, default=RESULT_FILE, help=f"result file (default {RESULT_FILE})")
    ap.add_argument("--workers", type=int, default=2, help="parallel compiled loops (default 2)")
    ap.add_argument("--measure-tolerance", action="store_true",
                    help="keep the rows; measure the tolerance of the recomputed subset on every libm code path and record it")
    args = ap.parse_args(argv)
    if args.measure_tolerance:
        rec = measure_tolerance(args.out)
        print(f"largest relative deviation {max(rec.max_deviation.values()):.3g} over {len(rec.variants)} variants -> {args.out}")
        return 0
    rows = network_reading_rows(case, workers=args.workers)
    write_rows(rows, args.out)
    print(f"rows written; record their tolerances with `{COMMAND} --measure-tolerance`")
    print(markdown(rows))
    return 0
