"""What seed 001's case study brings to ``smcgen bench``: its goals.

The paper reports no computation time.
"""
from smcgen.core.benchmark import CaseBenchmark, RatioGoal, SOELaw

__all__ = ["BENCHMARK"]

# the case study's benchmark declaration, read by smcgen bench (docs/performance.md)
BENCHMARK = CaseBenchmark(
    paper="Seed 001",
    # the FONTSM surface's D^lambda1 and D^(lambda2 - 1) (Eq. 7)
    soe_laws=(SOELaw(lambda law: (float(law.options["lambda1"]), float(law.options["lambda2"]) - 1.0), "pda_afsta_fontsm"),),
    ratio_goals=(RatioGoal("PDA FONTSM laws (GL, L = 200)",
                           ("pda_afsta_fontsm", "pda_msta_fontsm", "pda_amsta_fontsm", "pda_asta_fontsm"), 0.3),),
)
