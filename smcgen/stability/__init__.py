"""Symbolic stability and convergence checks, one module per case study."""
