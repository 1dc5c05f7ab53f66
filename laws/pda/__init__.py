"""Seed 001 (piezoelectric displacement amplifier): the FONTSM laws with the STA family of reaching
laws (AFSTA-, MSTA-, AMSTA-, ASTA-FONTSM), the Section 3 reaching-law laws, their shared frame
(:mod:`.common`) and stability analysis (:mod:`.analysis`)."""

__all__ = ["afsta_fontsm", "amsta_fontsm", "analysis", "asta_fontsm", "common", "implicit_analysis", "msta_fontsm",
           "sta_reaching"]
