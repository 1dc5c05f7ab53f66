"""Plants: one file per plant, each a subclass of :class:`smcgen.plant.Plant`."""
