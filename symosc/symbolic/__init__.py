"""Symbolic (CasADi SX) kinematics and dynamics built on a Pinocchio model."""

from symosc.symbolic.model import SymbolicModel, symbolic_model

__all__ = ["SymbolicModel", "symbolic_model"]
