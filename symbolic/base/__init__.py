"""Layer 1, the ground floor: strict JSON numbers, safe file output, progress bars and units (no lmict imports above :mod:`lmict.symbolic.errors`)."""
