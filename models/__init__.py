"""Plants: one file per plant, each a subclass of :class:`smcgen.core.plant.Plant`."""

__all__ = ["fomr", "fomr_single_track", "gtestd", "pda", "sliding_variable"]
