"""Move kernels of the rjMCMC mixture (paper §3.2.1): birth, death, exchange."""
