"""The bundled case studies, one package per paper, registered through the ``smcgen.cases`` entry
points (the mechanism a user's ``--model`` file goes through as well)."""

__all__ = ["fomr", "gtestd", "pda"]
