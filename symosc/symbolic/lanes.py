"""Mirrored subtrees (two arms, two legs) built in lock-step, for 2-lane generated code.

Two sibling subtrees with the same shape and joint types (the left and right arm of a
humanoid, mirrored through its sagittal plane) run the same recursive algorithms on
different numbers. :func:`lane_pairs` finds them; :class:`LaneConstants` then gives the
model's per-body constants so that both subtrees' expressions have the same shape: an
entry equal in both bodies stays a numeric constant (CasADi folds it, identically in
both), an entry that differs becomes a pair of symbols, one per lane, with their values.
CasADi then builds two isomorphic expression graphs, which code generation
(:mod:`symosc.codegen.lanes`) emits once, as 2-lane vector operations.

Values equal the plain build's to rounding, with one difference at non-finite inputs: a
constant that is 0 in one lane only is multiplied at run time instead of folded away, so
c·x gives NaN (not 0) for an infinite x and may give −0.0 where the plain build gives 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from symosc.symbolic.spatial import snap


@dataclass(frozen=True, eq=False)
class Lanes:
    """Lane structure of a symbolic model built with mirrored subtrees.

    Attributes:
        joints: (left joint, right joint) pairs of corresponding joints, lane 0 first.
        seeds: (lane-0 symbol, lane-1 symbol) pairs of corresponding scalar leaves:
            q, dq and the per-body constants that differ.
        parameters: (symbol, value) of every per-body constant symbol.
    """

    joints: tuple[tuple[int, int], ...]
    seeds: tuple[tuple[ca.SX, ca.SX], ...]
    parameters: tuple[tuple[ca.SX, float], ...]

    def joint_vector_seeds(self, model, x: ca.SX, per: str = "v") -> list:
        """Seed pairs of the entries of paired joints in a per-joint vector ``x``
        (:func:`joint_seeds` of :attr:`joints`)."""
        return joint_seeds(model, self.joints, x, per)


def joint_seeds(model, joints, x: ca.SX, per: str = "v") -> list:
    """Seed pairs of the entries of paired joints in a per-joint vector.

    Args:
        model: the Pinocchio model.
        joints: (lane-0 joint, lane-1 joint) pairs.
        x: SX vector indexed like q (``per='q'``) or like dq (``per='v'``).
        per: ``"q"`` or ``"v"``.

    Returns:
        (lane-0 entry, lane-1 entry) pairs.
    """
    index, size = (model.idx_qs, model.nqs) if per == "q" else (model.idx_vs, model.nvs)
    return [(x[index[a] + k], x[index[b] + k]) for a, b in joints for k in range(size[a])]


def _signature(model, joint: int):
    """Shape of the subtree at ``joint``: joint types and axes, children in order."""
    children = [j for j in range(1, model.njoints) if model.parents[j] == joint]
    kind = model.joints[joint].shortname()
    return (kind, model.nqs[joint], model.nvs[joint], tuple(_signature(model, c) for c in children))


def _subtree(model, joint: int) -> list[int]:
    """Joints of the subtree at ``joint``, in Pinocchio's (depth-first) order."""
    found = [joint]
    for j in range(joint + 1, model.njoints):
        if model.parents[j] in found:
            found.append(j)
    return found


def lane_pairs(model) -> tuple[tuple[int, int], ...]:
    """Corresponding joints of mirrored sibling subtrees, (lane 0, lane 1) pairs.

    Siblings (same parent joint) whose subtrees have the same signature (joint types,
    DOF and children, recursively) are paired in order of appearance; unaligned
    revolute joints must also have the same axis, so that the joint rotations have the
    same constant pattern. Subtrees of one joint are not paired (too little to share).
    """
    pairs = []
    used: set[int] = set()
    for parent in range(model.njoints):
        children = [j for j in range(1, model.njoints) if model.parents[j] == parent]
        for i, a in enumerate(children):
            if a in used:
                continue
            for b in children[i + 1:]:
                if b in used or _signature(model, a) != _signature(model, b):
                    continue
                left, right = _subtree(model, a), _subtree(model, b)
                if len(left) < 2 or not all(_same_axes(model, x, y) for x, y in zip(left, right)):
                    continue
                pairs += list(zip(left, right))
                used.update(left + right)
                break
    return tuple(pairs)


def _same_axes(model, a: int, b: int) -> bool:
    """True unless joints ``a`` and ``b`` are unaligned joints with different axes."""
    kind = model.joints[a].shortname()
    if "Unaligned" not in kind:
        return True
    return bool(np.array_equal(model.joints[a].extract().axis, model.joints[b].extract().axis))


class LaneConstants:
    """Per-body constants of a model, lock-step across paired joints.

    ``constants(joint, name, value_of)`` returns the SX constant ``value_of(joint)``
    (snapped like :func:`symosc.symbolic.spatial.constant`). For a joint in a lane pair,
    entries that differ between the two joints are symbols, created once per pair and
    ``name`` and recorded as seeds and parameters.
    """

    def __init__(self, pairs: tuple[tuple[int, int], ...]):
        self.pairs = pairs
        self.partner = {a: (b, 0) for a, b in pairs} | {b: (a, 1) for a, b in pairs}
        self._made: dict[tuple[int, str], ca.SX] = {}
        self.seeds: list[tuple[ca.SX, ca.SX]] = []
        self.parameters: list[tuple[ca.SX, float]] = []

    def __call__(self, joint: int, name: str, value_of) -> ca.SX:
        value = _snapped(value_of(joint))
        if joint not in self.partner:
            return ca.SX(ca.DM(value))
        key = (joint, name)
        if key not in self._made:
            other, lane = self.partner[joint]
            lanes = (value, _snapped(value_of(other)))
            if lane == 1:
                lanes = lanes[::-1]
            made = [ca.SX(ca.DM(lanes[0])), ca.SX(ca.DM(lanes[1]))]
            for index in zip(*np.nonzero(lanes[0] != lanes[1])):
                pair = []
                for k in range(2):
                    symbol = ca.SX.sym(f"c{len(self.parameters)}")
                    self.parameters.append((symbol, float(lanes[k][index])))
                    made[k][int(index[0]), int(index[1])] = symbol
                    pair.append(symbol)
                self.seeds.append((pair[0], pair[1]))
            first = joint if lane == 0 else other
            second = other if lane == 0 else joint
            self._made[first, name], self._made[second, name] = made
        return self._made[key]

    def lanes(self, model, q: ca.SX, dq: ca.SX) -> Lanes | None:
        """The :class:`Lanes` of the built model (``None`` without pairs)."""
        if not self.pairs:
            return None
        seeds = joint_seeds(model, self.pairs, q, per="q") + joint_seeds(model, self.pairs, dq)
        return Lanes(joints=self.pairs, seeds=tuple(seeds + self.seeds), parameters=tuple(self.parameters))


def _snapped(value) -> np.ndarray:
    """``value`` (scalar, vector or matrix) as a 2-D array (vectors as columns), entries
    within 1e-12 of -1, 0, 1 snapped to them."""
    array = np.atleast_2d(np.asarray(value, dtype=float).T).T if np.ndim(value) else np.array([[float(value)]])
    return np.vectorize(snap)(array) if array.size else array
