"""What seed 000's case study brings to ``smcgen bench``: its goals and the law the run timing edits.

The paper reports no computation time.
"""
from smcgen.core.benchmark import CaseBenchmark, LawEdit, OperatorGoal, RatioGoal, SOELaw

__all__ = ["BENCHMARK"]

# the case study's benchmark declaration, read by smcgen bench (docs/performance.md)
BENCHMARK = CaseBenchmark(
    paper="Seed 000",
    soe_laws=(SOELaw(lambda law: (float(law.options["phi"]),)),),  # the proposed law's one fractional surface D^phi
    ratio_goals=(RatioGoal("PID laws", ("gtestd_pid", "gtestd_pid_retuned"), 1.0),),
    operator_goals=(OperatorGoal("seed 000 proposed law", 60.0, 1024),),
    # the seed-000 PID's derivative gain (the re-tuned PID declares its own)
    law_edit=LawEdit("gtestd_pid", "laws/gtestd/pid.py", "K_td", "-0.05", "-0.06"),
)
