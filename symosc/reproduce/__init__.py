"""Reproductions of the papers' experiments in MuJoCo, one module per paper, each writing a
Markdown report with its plots and numbers.

- :mod:`symosc.reproduce.vuong`: Vuong et al., Fig. 2 (discrete gain limits of PD computed
  torque) and Fig. 4 (conventional vs multi-rate OSC on the PA10);
- :mod:`symosc.reproduce.admittance`: the admittance paper's experiments (pan-tilt and 4-DOF
  exoskeleton under an operator's wrench, best scenario and worst case, Figs. 7-12);
- :mod:`symosc.reproduce.wu`: Wu, Ott, Dietrich, Experiments #1 (tracking, nominal and with
  arm-link mass errors, Tables II-III) and #2 (interaction, Figs. 6-7) on the G1 upper body;
- :mod:`symosc.reproduce.basso`: Basso & Pettersen Sec. 5, tpfl on the aiauv across the
  workspace boundary (Figs. 2-4, m̌_i over time).

Run: ``python -m symosc.reproduce fig2|fig4|admittance|wu|basso [--out DIR] [--quick]``.
"""
