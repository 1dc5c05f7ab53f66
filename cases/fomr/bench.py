"""What seed 002's case study brings to ``smcgen bench``: Table 3's computation time and its goal."""
from smcgen.core.benchmark import CaseBenchmark, StepTimeFigure

__all__ = ["BENCHMARK"]

# the case study's benchmark declaration, read by smcgen bench (docs/performance.md)
BENCHMARK = CaseBenchmark(
    paper="Seed 002",
    step_time=StepTimeFigure(23.1e-3, "Seed 002 Table 3", "an average consuming time",
                             "for this method on the robot's 2.59 GHz PC (100 experiments; what the time covers is not stated)"),
    float_goals=("fomr_fst_smc",),
)
