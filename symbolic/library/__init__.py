"""Layer 15: the plant library: standard underactuated benchmarks with cited parameters, their suggested
problems, and the paper's own choices (its factorization, its case, its DC motor)."""
