"""Layer 13: certified tracking of feasible references, a variant of the regulation pipeline."""
