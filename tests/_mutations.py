"""Mutations of a law through its builder, shared by the analysis mutation tests."""


def output_mutated(cls, out_name: str, fn, **kw):
    """A copy of ``cls`` whose output ``out_name`` is ``fn(value)`` (a change after the control tag), built with ``kw``."""

    class Mutated(cls):
        def define(self, b):
            out0 = b.output
            b.output = lambda name, value: out0(name, fn(value) if name == out_name else value)
            try:
                super().define(b)
            finally:
                b.output = out0

    return Mutated(**kw)
