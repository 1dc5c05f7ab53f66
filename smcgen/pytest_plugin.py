"""pytest plugin: a model file's laws as tests (``pytest --smcgen-model my_plant.py``).

Installed with smcgen (entry point ``pytest11``), so in any folder ``pytest --smcgen-model FILE``
(repeatable) collects, for every law of the model file (:mod:`smcgen.pipeline.user`):

``FILE::LAW::condition[NAME]``
    each required condition of :meth:`smcgen.core.law.Law.conditions` passes for the law's default
    parameters and assumptions; a condition listed in the file's ``EXPECTED_FAILURES = {law:
    {condition: reason}}`` is expected to fail (``xfail``, strict: an error once it passes);
``FILE::LAW::compile[double]``, ``compile[float]``
    the law's C, exactly as ``smcgen generate`` writes it, compiles with the host compiler under
    :data:`smcgen.cbuild.compiler.STRICT_FLAGS` (float: :data:`~smcgen.cbuild.compiler.FLOAT_FLAGS`)
    and ``-O2`` (warnings are errors);
``FILE::LAW::verify[SCENE]``
    the generated C closed loop (law and plant) equals the Python reference bit for bit in double
    on every scene (:func:`smcgen.pipeline.verify.verify_one`);
``FILE::LAW::float[SCENE]``
    the float build of the law, driving the plant, stays within the stated envelope of the double
    reference (:func:`smcgen.pipeline.verify.float_envelope`; bound ``FLOAT_BOUND`` of the file,
    default :data:`smcgen.pipeline.verify.FLOAT_ENVELOPE_BOUND`).

Instead of the option, a ``conftest.py`` can name the files (paths relative to it)::

    pytest_plugins = ["smcgen.pytest_plugin"]   # needed only where plugin autoloading is off
    SMCGEN_MODELS = ["my_plant.py"]

or an ini file (``smcgen_models``, paths relative to it).  ``--smcgen-horizon T`` verifies only the
first ``T`` seconds of each scene.

Fixtures for the user's own assertions, parametrized over the laws (and scenes) of the loaded
model files; ``@pytest.mark.smcgen(law=..., scene=...)`` narrows them to one law or scene:

``smcgen_law``
    the :class:`~smcgen.core.law.Law` (``smcgen_law.instance()`` is the Python reference step);
``smcgen_closed_loop``
    a :class:`SceneLoop`: the scene's :class:`~smcgen.core.simulate.ClosedLoop` (``.loop``) with
    ``run_reference()``, ``run_c()`` (generated C, double) and ``run_float()`` (float law);
``smcgen_c_step``
    the generated C law stepped from Python (:class:`smcgen.cbuild.compiled.CLawInstance`: the
    interface of :class:`~smcgen.core.law.LawInstance`, ``step(**inputs) -> {output: value}``).
"""
from __future__ import annotations

import ast
import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import pytest

from smcgen.cbuild.compiler import FLOAT_FLAGS, OPT_FLAGS, STRICT_FLAGS, compile_check, find_compiler
from smcgen.cbuild.compiled import c_law_instance, run_c, run_driver
from smcgen.core.params import SmcgenError
from smcgen.pipeline.generate import failure_text, law_source_files
from smcgen.pipeline.user import case_from_module, expected_failures, law_conditions, load_module
from smcgen.pipeline.verify import float_envelope, scene_float_bound, verify_one, verify_pairs

__all__ = ["SmcgenCheckFailed", "pytest_addoption", "pytest_configure", "model_paths", "pytest_collect_file",
           "pytest_collection_modifyitems", "ModelFile", "LawNode", "CheckItem", "SceneLoop",
           "pytest_generate_tests", "smcgen_law", "smcgen_closed_loop", "smcgen_c_step"]

FIXTURES = ("smcgen_law", "smcgen_closed_loop", "smcgen_c_step")
_MODELS = pytest.StashKey["_Models"]()


class SmcgenCheckFailed(AssertionError):
    """A check of the plugin failed; its message is the whole report (no traceback)."""


def pytest_addoption(parser):
    """Add ``--smcgen-model`` and ``--smcgen-horizon`` and the ini value ``smcgen_models``."""
    group = parser.getgroup("smcgen", "smcgen model files")
    group.addoption("--smcgen-model", action="append", default=[], metavar="FILE",
                    help="collect the checks of this smcgen model file (repeatable): conditions, strict compilation, "
                         "bit-identical double closed loops, float envelope")
    group.addoption("--smcgen-horizon", type=float, default=None, metavar="T",
                    help="verify only the first T seconds of each scene")
    parser.addini("smcgen_models", type="paths", default=[], help="smcgen model files to collect (relative to the ini file)")


def pytest_configure(config):
    """Register the ``smcgen`` marker and load the model files named by the options and ini."""
    config.addinivalue_line("markers", "smcgen(law=None, scene=None): run the smcgen fixtures for this law / scene only")
    config.stash[_MODELS] = _Models(config)


# --- which model files ------------------------------------------------------------------------------
def model_paths(config) -> list[Path]:
    """The model files of this session: ``--smcgen-model``, ``SMCGEN_MODELS`` of conftest files, ini."""
    out = [Path(config.invocation_params.dir, p) for p in config.getoption("smcgen_model") or []]
    for plugin in config.pluginmanager.get_plugins():
        models = getattr(plugin, "SMCGEN_MODELS", None)
        origin = getattr(plugin, "__file__", None)
        if models is None or origin is None:
            continue
        if isinstance(models, (str, Path)):
            models = [models]
        out += [Path(origin).parent / p for p in models]
    out += _unloaded_conftest_models(config)
    out += [Path(p) for p in config.getini("smcgen_models")]
    seen, uniq = set(), []
    for p in out:
        r = p.resolve()
        if r not in seen:
            seen.add(r)
            uniq.append(r)
    return uniq


@dataclass
class _Model:
    path: Path
    module: object
    case: object
    expected: dict = field(default_factory=dict)

    def law_keys(self) -> list[str]:
        return [e.key for e in self.case.law_entries()]


class _Models:
    """The loaded model files of a session (each loaded once), and the built laws."""

    def __init__(self, config):
        self.config = config
        self._models: dict[Path, _Model] = {}
        self.collected: set[Path] = set()

    def get(self, path: Path) -> _Model:
        path = Path(path).resolve()
        if path not in self._models:
            mod = load_module(path)
            case = case_from_module(mod)
            self._models[path] = _Model(path, mod, case, expected_failures(mod, set(e.key for e in case.law_entries())))
        return self._models[path]

    def all(self) -> list[_Model]:
        return [self.get(p) for p in model_paths(self.config)]

    def targets(self, with_scene: bool, law: str | None = None, scene: str | None = None) -> list[tuple]:
        """``(model path, law key, scene key or None)`` of every law (or law and verified scene)."""
        out = []
        for m in self.all():
            for key in m.law_keys():
                if law is not None and key != law:
                    continue
                if not with_scene:
                    out.append((m.path, key, None))
                    continue
                for sc, k in verify_pairs(m.case, key):
                    if scene is None or sc.key == scene:
                        out.append((m.path, key, sc.key))
        return out


def _unloaded_conftest_models(config) -> list[Path]:
    """``SMCGEN_MODELS`` of the invocation folder's ``conftest.py`` when pytest did not load it.

    pytest loads the conftest files along its arguments; ``pytest ../my_plant.py::law::check`` (a node
    id as the plugin prints it, for a model file beside the folder) skips the invocation folder's
    conftest, so its ``SMCGEN_MODELS`` list (a literal list of paths) is read here without running it.
    """
    conf = Path(config.invocation_params.dir, "conftest.py").resolve()
    loaded = {Path(f).resolve() for f in (getattr(p, "__file__", None) for p in config.pluginmanager.get_plugins()) if f}
    if not conf.is_file() or conf in loaded:
        return []
    try:
        tree = ast.parse(conf.read_text())
    except (OSError, SyntaxError, ValueError):
        return []
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "SMCGEN_MODELS" for t in node.targets):
            try:
                models = ast.literal_eval(node.value)
            except ValueError:
                return []
            models = [models] if isinstance(models, str) else models
            return [conf.parent / str(p) for p in models]
    return []


# --- collection -------------------------------------------------------------------------------------
def pytest_collect_file(file_path, parent):
    """A model file named by ``--smcgen-model`` (or the ini, or ``SMCGEN_MODELS``) becomes a test collector."""
    p = Path(file_path).resolve()
    if p in model_paths(parent.config):
        return ModelFile.from_parent(parent, path=p)
    return None


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(session, config, items):
    """Model files outside the collected folders are collected here (before -k and -m select)."""
    models = config.stash[_MODELS]
    for p in model_paths(config):
        if p in models.collected:
            continue
        node = ModelFile.from_parent(session, path=p, nodeid=_nodeid(config, p))
        items.extend(session.genitems(node))


def _nodeid(config, path: Path) -> str:
    """The node id of a model file outside the collected folders: its path relative to the rootdir
    (``../my_plant.py``), so the ids pytest prints are ids it accepts for selection, never ``::...``."""
    return Path(os.path.relpath(path, config.rootpath)).as_posix()


def _collection_failure(node, excinfo, fname: str, law: str | None):
    """A collection error of a model file as one line: smcgen's own message, or the user code's
    exception (type and message) with the file and law; the traceback with ``SMCGEN_DEBUG=1``."""
    exc = excinfo.value
    if isinstance(exc, SmcgenError):
        return f"smcgen: {exc}"
    if os.environ.get("SMCGEN_DEBUG"):
        return pytest.Collector.repr_failure(node, excinfo)
    where = f"model file {fname}" + (f": law {law}" if law else "")
    return f"smcgen: {where}: {type(exc).__name__}: {exc} (SMCGEN_DEBUG=1 shows the traceback)"


class ModelFile(pytest.File):
    """A model file: one collector per law."""

    def collect(self):
        models = self.config.stash[_MODELS]
        models.collected.add(Path(self.path).resolve())  # (a File node is also made for files that are not collected)
        model = models.get(self.path)
        for key in model.law_keys():
            yield LawNode.from_parent(self, name=key, model=model)

    def repr_failure(self, excinfo, style=None):
        return _collection_failure(self, excinfo, self.path.name, None)


class LawNode(pytest.Collector):
    """One law of a model file: its conditions, compilation, double and float closed loops."""

    def __init__(self, *, model: _Model, **kw):
        super().__init__(**kw)
        self.model = model

    @cached_property
    def entry(self):
        return self.model.case.entry(self.name)

    def collect(self):
        law = self.model.case.with_plant(self.entry.factory())  # builds the step graph: an error in define() is a collection error here
        expected = dict(self.model.expected.get(self.name, {}))
        checks = [c for c in law_conditions(law, law.resolve()) if c.required]
        unknown = sorted(set(expected) - {c.name for c in checks})
        if unknown:
            raise SmcgenError(f"model file {self.model.path.name}: EXPECTED_FAILURES[{self.name!r}] names {unknown[0]!r}, "
                              f"not a required condition of the law; conditions: {', '.join(c.name for c in checks)}")
        for c in checks:
            item = CheckItem.from_parent(self, name=f"condition[{c.name}]", check=("condition", c.name))
            if c.name in expected:
                item.add_marker(pytest.mark.xfail(reason=expected[c.name] or "listed in EXPECTED_FAILURES", strict=True,
                                                  raises=SmcgenCheckFailed))
            yield item
        for precision in ("double", "float"):
            yield CheckItem.from_parent(self, name=f"compile[{precision}]", check=("compile", precision))
        for sc, _ in verify_pairs(self.model.case, self.name):
            yield CheckItem.from_parent(self, name=f"verify[{sc.key}]", check=("verify", sc.key))
            yield CheckItem.from_parent(self, name=f"float[{sc.key}]", check=("float", sc.key))

    def repr_failure(self, excinfo, style=None):
        return _collection_failure(self, excinfo, self.model.path.name, self.name)


class CheckItem(pytest.Item):
    """One check of a law (see the module docstring)."""

    def __init__(self, *, check: tuple, **kw):
        super().__init__(**kw)
        self.check = check

    @property
    def model(self) -> _Model:
        return self.parent.model

    def _loop(self, scene: str):
        case = self.model.case
        cl = case.scenario(scene).closed_loop(case, self.parent.name)
        h = self.config.getoption("smcgen_horizon")
        return cl.truncated(max(1, int(round(h / cl.law.Ts)))) if h else cl

    def runtest(self):
        kind, arg = self.check
        case, key = self.model.case, self.parent.name
        if kind == "condition":
            law = case.with_plant(self.parent.entry.factory())
            c = next(c for c in law_conditions(law, law.resolve()) if c.name == arg)
            if not c.passed or c.applies is False:  # as smcgen inspect: a condition whose analysis does not apply fails
                why = "" if c.applies is not False else "\n  the analysis does not apply: " + "; ".join(
                    f"{e.what}: {e.differs}" for e in c.evidence if not e.applies)
                raise SmcgenCheckFailed(f"[FAIL] {failure_text(c)}" + (f"\n  {c.detail}" if c.detail else "") + why)
        elif kind == "compile":
            files = law_source_files(case, self.parent.entry, arg, allow_unverified=True)
            flags = [*(FLOAT_FLAGS if arg == "float" else STRICT_FLAGS), *OPT_FLAGS]
            cc = find_compiler()
            r = compile_check(files, flags, cc)
            if r.returncode != 0 or r.stderr.strip():
                raise SmcgenCheckFailed(f"{cc} {' '.join(flags)} on {', '.join(sorted(files))}:\n{r.stderr[:4000]}")
        elif kind == "verify":
            sc = case.scenario(arg)
            h = self.config.getoption("smcgen_horizon")
            r = verify_one(case, sc, key, h)
            if not (r["passed"] and r["bit_identical"]):
                raise SmcgenCheckFailed(f"generated C vs Python reference on {case.key}:{arg}: bit-identical {r['bit_identical']}, "
                                        f"max rel |dx| {r['max_rel_dx']:.3g}, |du| {r['max_rel_du']:.3g}, C status {r['c_status']}, "
                                        f"compared {r['compared_samples']} of {r['samples']} samples")
        elif kind == "float":
            bound = scene_float_bound(case, key, arg)
            r = float_envelope(self._loop(arg), bound)
            if not r["passed"]:
                raise SmcgenCheckFailed(f"float build on {case.key}:{arg}: state envelope {r['envelope']:.3g} > bound {bound:g} "
                                        f"(compared {r['compared_samples']} of {r['samples']} samples, float status "
                                        f"{r['float_status']}); set FLOAT_BOUND in the model file to state another bound")
        self.user_properties.append((kind, arg))

    def repr_failure(self, excinfo, style=None):
        if isinstance(excinfo.value, (SmcgenCheckFailed, SmcgenError)):
            return str(excinfo.value)
        return super().repr_failure(excinfo, style)

    def reportinfo(self):
        return self.path, None, f"{self.parent.name}::{self.name}"


# --- fixtures ---------------------------------------------------------------------------------------
class SceneLoop:
    """One law on one scene of a model file: the closed loop and its runs (each computed once).

    Attributes
    ----------
    case : CaseStudy
        The model file's case study.
    scene : Scenario
        The scene.
    law : Law
        The law (built).
    loop : ClosedLoop
        The scene's closed loop of the law (the whole horizon).
    """

    def __init__(self, case, scene, law_key: str):
        self.case, self.scene, self.law_key = case, scene, law_key
        self.loop = scene.closed_loop(case, law_key)
        self.law = self.loop.law
        self._runs: dict = {}

    def _run(self, kind, fn):
        if kind not in self._runs:
            self._runs[kind] = fn()
        return self._runs[kind]

    def run_reference(self):
        """The Python reference run (:class:`~smcgen.core.simulate.SimResult`)."""
        return self._run("reference", self.loop.run_reference)

    def run_c(self):
        """The generated C closed loop in double (bit-identical to the reference)."""
        return self._run("c", lambda: run_c(self.loop))

    def run_float(self):
        """The float build of the law driving the plant (in double); ``status`` is the first non-OK step status."""
        return self._run("float", lambda: run_driver(self.loop, "float"))


def pytest_generate_tests(metafunc):
    """Parametrize a test that uses a smcgen fixture over the laws (and scenes) of the model files,
    narrowed by its ``@pytest.mark.smcgen(law=..., scene=...)``.
    """
    used = [f for f in FIXTURES if f in metafunc.fixturenames]
    if not used:
        return
    models = metafunc.config.stash[_MODELS]
    m = metafunc.definition.get_closest_marker("smcgen")
    law, scene = (m.kwargs.get("law"), m.kwargs.get("scene")) if m else (None, None)
    if not model_paths(metafunc.config):
        raise pytest.UsageError(f"{metafunc.definition.nodeid} uses {used[0]}, but no smcgen model file is given: "
                                "pass --smcgen-model FILE or set SMCGEN_MODELS = [...] in conftest.py")
    targets = models.targets("smcgen_closed_loop" in used, law, scene)
    if not targets:
        raise pytest.UsageError(f"{metafunc.definition.nodeid}: no law{' / scene' if scene else ''} of the smcgen model files "
                                f"matches law={law!r} scene={scene!r}")
    ids = [k if sc is None else f"{k}-{sc}" for _, k, sc in targets]
    metafunc.parametrize("_smcgen_target", targets, ids=ids, indirect=True)


@pytest.fixture
def _smcgen_target(request):
    return request.param


@pytest.fixture
def smcgen_law(request, _smcgen_target):
    """The law (built) of this test's parametrization.

    Examples
    --------
    In a test module run with ``pytest --smcgen-model FILE``, a test asks for the fixture by name and
    runs once per law of the file:

    >>> def test_at_rest_the_control_is_zero(smcgen_law):
    ...     assert smcgen_law.instance().step(y=0.0, y_ref=0.0, y_ref_dot=0.0)["u"] == 0.0

    What the test sees, for one law (outside pytest):

    >>> from smcgen.laws.tde_sliding_mode import TDESlidingMode
    >>> test_at_rest_the_control_is_zero(TDESlidingMode(0.01, order=1))
    """
    path, key, _ = _smcgen_target
    return request.config.stash[_MODELS].get(path).case.law(key)


@pytest.fixture
def smcgen_closed_loop(request, _smcgen_target):
    """The law on one scene: a :class:`SceneLoop` (``.loop``, ``run_reference()``, ``run_c()``, ``run_float()``).

    Examples
    --------
    A test run once per law and scene of the model files (``run_c()`` would compile the law's C):

    >>> def test_the_error_ends_small(smcgen_closed_loop):
    ...     r = smcgen_closed_loop.run_reference()
    ...     assert abs(r["e"][-1]) < 1e-3

    What the test sees, for a model file's plant and law on its first scene (outside pytest):

    >>> import types
    >>> from pathlib import Path
    >>> from smcgen.core import Plant, Signal
    >>> from smcgen.laws.tde_sliding_mode import TDESlidingMode
    >>> from smcgen.pipeline.user import case_from_module
    >>> class Lag(Plant):
    ...     name = "lag"
    ...     states, x0, inputs, outputs = (Signal("y"),), (0.0,), (Signal("u"),), (Signal("y"),)
    ...     def dynamics(self, x, u, d, th):
    ...         return -x.y + u.u
    >>> model = types.ModuleType("lag_model")
    >>> model.__smcgen_path__ = Path("lag_model.py")
    >>> model.PLANT, model.LAWS = Lag, [TDESlidingMode(0.01, name="lag_smc", order=1)]
    >>> case = case_from_module(model)
    >>> [s.key for s in case.scenarios()]
    ['step', 'sine']
    >>> test_the_error_ends_small(SceneLoop(case, case.scenario("step"), "lag_smc"))
    """
    path, key, scene = _smcgen_target
    case = request.config.stash[_MODELS].get(path).case
    return SceneLoop(case, case.scenario(scene), key)


@pytest.fixture
def smcgen_c_step(request, _smcgen_target):
    """The generated C law of this test's parametrization, stepped from Python (default parameters).

    Examples
    --------
    The C step has the interface of the Python reference (:class:`~smcgen.core.law.LawInstance`):
    ``step(**inputs)`` returns the outputs by name and ``status`` the step's status code.

    >>> def test_a_nan_input_is_refused(smcgen_c_step):
    ...     smcgen_c_step.step(y=float("nan"), y_ref=0.0, y_ref_dot=0.0)
    ...     assert smcgen_c_step.status == 1  # STATUS_NONFINITE_INPUT, state unchanged

    The same test on the reference of one law (outside pytest, without compiling):

    >>> from smcgen.laws.tde_sliding_mode import TDESlidingMode
    >>> test_a_nan_input_is_refused(TDESlidingMode(0.01, order=1).instance())
    """
    path, key, scene = _smcgen_target
    case = request.config.stash[_MODELS].get(path).case
    sc = case.scenario(scene) if scene else next(s for s in case.scenarios() if key in s.laws)
    return c_law_instance(sc.closed_loop(case, key))
