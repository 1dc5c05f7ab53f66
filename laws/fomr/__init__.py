"""Seed 002 (four-wheel omnidirectional mobile robot): FST-SMC with the MFNN estimator and the TSMC /
DTSMC baselines on the inverse system, their shared frame (:mod:`.common`) and stability analysis
(:mod:`.analysis`)."""

__all__ = ["analysis", "common", "dtsmc", "fst_smc", "tsmc"]
