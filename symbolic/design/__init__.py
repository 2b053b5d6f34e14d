"""Layer 9, stage 4: the PDC design by LMIs (12)-(13), its exact certificate, the torque claims, the region
search and the control law."""
