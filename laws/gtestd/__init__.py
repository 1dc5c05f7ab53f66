"""Seed 000 (quartz-lamp ground thermal test device): the PID baseline, the TDE-MFIPIDC family and the
proposed TDE-ANNGFOFTSMC-MFIPIDC, their shared frame (:mod:`.common`), readable equations
(:mod:`.equations`) and stability analysis (:mod:`.analysis`)."""

__all__ = ["analysis", "common", "equations", "pid", "tde_anngfoftsmc_mfipidc", "tde_gfoftsmc_mfipidc",
           "tde_gtsmc_mfipidc", "tde_mfipidc"]
