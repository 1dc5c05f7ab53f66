"""The firmware-test vocabulary in one namespace: flags and compile tools (smcgen.cbuild.compiler),
drivers (smcgen.cbuild.firmware), the registered laws' committed files (smcgen.pipeline)."""
from smcgen.cbuild import firmware as _drivers
from smcgen.cbuild.compiler import (DOUBLE_LIBM, EXACT_FLAGS, FLOAT_FLAGS, HOST_CCS, M4F_CC, M4F_FLAGS, OPT_FLAGS,  # noqa: F401
                                    SANITIZE_FLAGS, STRICT_FLAGS, CompileError, compile_c, double_precision_symbols, have,
                                    symbols, undefined_symbols)
from smcgen.cbuild.firmware import FUZZ_CALLS, longest_memory  # noqa: F401
from smcgen.codegen.generate import law_prefix  # noqa: F401
from smcgen.pipeline.firmware import example_files, example_scene  # noqa: F401
from smcgen.pipeline.generate import generated_laws, law_files  # noqa: F401
from smcgen.pipeline.generate import law_of as _law
from smcgen.pipeline.verify import law_scene  # noqa: F401


def driver_sources(key, precision="double", closed_loop=None):
    return _drivers.driver_sources(_law(key), dict(law_files(key, precision)), precision, closed_loop)


def fuzz_source(key, precision="double", n_calls=FUZZ_CALLS):
    return _drivers.fuzz_source(_law(key), dict(law_files(key, precision)), precision, n_calls)


def short_loop(case, sc, key, n_max):
    """The scene's closed loop of ``key`` cut to its first ``n_max`` samples."""
    return sc.closed_loop(case, key).truncated(n_max)
