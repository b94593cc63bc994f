"""Floating-point and exact numerics: Lyapunov and Riccati solvers (float, mpmath, casadi), norms,
LMIs, exact spectra, the conditions, Lemma 1's exact and float views, exact discretization and
simulation."""
