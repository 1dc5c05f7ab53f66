"""The core of smcgen: named signals and parameters, plants, laws and their step builder, the
reference simulation, result tables and the symbolic analysis tools.  The core names no paper and
imports neither the code generator nor the pipeline.

The author API (what a plant or law file needs) is re-exported here::

    from smcgen.core import Law, Param, ParamSet, Plant, Signal, positive
"""
from .case import CaseStudy, LawEntry, Scenario, TuningSetup, law_factory
from .law import BuiltStep, CheckResult, Law, LawInstance, Option, Slot, StepBuilder, Tag, option_text
from .params import (Condition, Param, ParameterError, ParamSet, Relation, SmcgenError, in_range, negative, nonnegative,
                     nonzero, odd_positive_integer, positive, positive_integer, UnknownNameError)
from .plant import Plant
from .simulate import ClosedLoop, SimResult, compare
from .symbolic import Signal, Vars, sig
from .tables import Table

__all__ = [
    "BuiltStep", "CaseStudy", "CheckResult", "ClosedLoop", "Condition", "Law", "LawEntry", "LawInstance", "Option", "Param", "ParamSet",
    "ParameterError", "Plant", "Relation", "Scenario", "SimResult", "Signal", "Slot", "SmcgenError", "StepBuilder",
    "Table", "Tag", "TuningSetup", "UnknownNameError", "Vars", "compare", "in_range", "law_factory", "negative", "nonnegative", "nonzero",
    "odd_positive_integer", "option_text", "positive", "positive_integer", "sig",
]
