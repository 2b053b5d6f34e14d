"""Layer 10, stage 5: the true plant in closed loop, measured rather than proved.

:mod:`.simulation` integrates the nonlinear plant (optionally behind the paper's DC motor) under a designed law
and records the trajectory; :mod:`.montecarlo` samples starts in the certified ellipsoid and checks the decay
rate and the box the certificate promises, and maps the stabilized region of a plane; :mod:`.figures` draws the
paper's figures; :mod:`.baseline` compares the design with an LQR of the linearization; :mod:`.plantcheck`
spot-checks the simulated right-hand side against 256-bit ball arithmetic. The layer may import only from the layers
below it (errors, base, text, intervals, model, machine, problem, sector, design); sampled, robust, tracking and files
layers above build on it.
"""
