"""Control laws, one file per law family, built from the reusable blocks of :mod:`smcgen.laws.blocks`."""

__all__ = ["blocks", "fomr", "gtestd", "pda", "probes", "tde_sliding_mode"]
