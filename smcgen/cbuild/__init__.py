"""Building and running generated C: compilers, flags and the build cache (:mod:`.compiler`), compiled
closed loops stepped through ctypes (:mod:`.compiled`), test, fuzz and analysis drivers around a law's C
(:mod:`.firmware`) and processor-in-the-loop runs on an emulated Cortex-M4F (:mod:`.pil`).

The C itself is written by :mod:`smcgen.codegen` (a law and a configuration to files); this package
takes those files and compiles, links and runs them.  It names no law, plant or case study.
"""

__all__: list[str] = []
