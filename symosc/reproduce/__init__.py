"""Reproductions of the papers' experiments in MuJoCo, one module per paper, each writing a
Markdown report with its plots and numbers.

- :mod:`symosc.reproduce.vuong`: Vuong et al., Fig. 2 (discrete gain limits of PD computed
  torque) and Fig. 4 (conventional vs multi-rate OSC on the PA10).

Run: ``python -m symosc.reproduce fig2|fig4 [--out DIR]``.
"""
