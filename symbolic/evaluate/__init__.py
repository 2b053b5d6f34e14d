"""Layer 10, stage 5: the true plant in closed loop: simulation, Monte Carlo of the certificate, figures and the LQR baseline."""
