"""Control laws, one file per law family, built from the reusable blocks of :mod:`smcgen.laws.blocks`."""
