"""Stage ``gains``: gain conditions of the controllers (Vuong et al.) and their verification.

Modules, one step each: :mod:`.sampling` (joint-limit box, A, Â, J on states),
:mod:`.constants` (robot constants: sampling, local optimisation, guaranteed bounds),
:mod:`.discrete` (discrete-time limits, Lemma 1, eqs. (16)-(21), (24)),
:mod:`.lyapunov` (P, Q of eqs. (38)-(41), derived with sympy), :mod:`.lyapunov_check`
(numerical checks of Q), :mod:`.conditions`, :mod:`.config` and :mod:`.verify`
(the public entry :func:`verify`).
"""

from symosc.gains.config import Gains
from symosc.gains.verify import VerificationResult, verify

__all__ = ["Gains", "VerificationResult", "verify"]
