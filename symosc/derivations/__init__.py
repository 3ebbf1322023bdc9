"""Closed-form (sympy) derivations that check the papers' formulas against the robots.

- :mod:`symosc.derivations.orientation`: R(q), the world angular Jacobian J_gω, the xyz
  Euler angles O(q) and the analytic Jacobian J_aω = T(O)⁻¹ J_gω (the admittance paper,
  eqs. (39), (42), (44)) read from a robot's Pinocchio model; the paper's linear
  orientation models (9), (10), (12), (14) and constant Jacobians (43), (45)-(49), where
  they are exact.
- :mod:`symosc.derivations.errors`: their errors over the joint-limit box (seeded samples
  and the worst point refined), and the joint-space PD gains of Tables 1-4 against the
  discrete-time limit with the robots' armature.

``python -m symosc.derivations.orientation`` writes
``benchmarks/results/orientation_models.json``.
"""
