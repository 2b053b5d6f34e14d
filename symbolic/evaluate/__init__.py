"""Layer 10, stage 5: the true plant in closed loop, measured rather than proved.

:mod:`.simulation` integrates the nonlinear plant (optionally behind the paper's DC motor) under a designed law
and records the trajectory; :mod:`.batch` integrates many closed loops at once by fixed-step RK4;
:mod:`.montecarlo` samples starts in the certified ellipsoid and checks every claim of the certificate along the
runs; :mod:`.region` maps the stabilized region of a coordinate plane; :mod:`.plotting` holds the figure
primitives (style, rendering, saving) and :mod:`.figures` draws the paper's figures with them; :mod:`.baseline`
compares the design with an LQR of the linearization; :mod:`.plantcheck` spot-checks the simulated right-hand
side against 256-bit ball arithmetic. The layer may import only from the layers below it (errors, base, text,
intervals, model, machine, problem, sector, design); sampled, robust, tracking and files build on it.
"""
