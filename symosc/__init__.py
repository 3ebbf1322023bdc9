"""symosc: symbolic code generation of operational-space controllers.

Pipeline (one stage per module): ``load_robot`` → ``symbolic_model`` → ``opspace`` →
controller (``build_controller``) → ``generate`` (C + meta.json, compiled) → ``load``.
"""

__version__ = "0.1.0"

from symosc.api import generate, load  # noqa: E402
from symosc.robot import builtin_robots, load_robot  # noqa: E402

__all__ = ["__version__", "builtin_robots", "generate", "load", "load_robot"]
