"""Hypothesis strategies shared by the loader fuzzers: garbage values, mutations of XML
trees and bytes, and a TOML writer for generated metadata dictionaries.

A mutation is a list of operations, each one drawn integer decoded as (kind, a, b, c)
and applied deterministically (indices taken modulo the sizes they select from), so
hypothesis can shrink a failing input to its fewest, smallest operations.
"""

from __future__ import annotations

import copy
import datetime
import math
import re
import tempfile
import xml.etree.ElementTree as ElementTree
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.configuration import set_hypothesis_home_dir

# Nothing of hypothesis' is written into the repository: no example database (FUZZ) and
# its cache of constants in the system's temporary folder, not in .hypothesis/.
set_hypothesis_home_dir(Path(tempfile.gettempdir()) / "symosc-hypothesis")

#: Settings of every fuzz test: reproducible (derandomize), no example database in the
#: repository, no deadline (a load is timed by the harness, not by hypothesis).
FUZZ = settings(deadline=None, derandomize=True, database=None, print_blob=False,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.large_base_example, HealthCheck.filter_too_much])

#: Attribute values that are not what a field expects: empty, non-finite, huge, tiny,
#: wrong counts, words, unicode, line breaks, markup, paths, special files.
GARBAGE = ("", " ", "nan", "-nan", "inf", "-inf", "1e308", "-1e308", "1e400", "1e-310", "0", "-0", "-1", "1",
           "2", "3", "1e6", "-1e6", "abc", "0x10", "1,2,3", "1 2", "0 0 0", "1 0 0", "0 0 1", "0 0 0 0", "1 0 0 0",
           "nan nan nan", "inf 0 0", "1e308 1e308 1e308", "1 2 3 4", "1 2 3 4 5 6 7 8 9 10", "-1 -1 -1", "true",
           "false", "é", "😀", "a\nb", "a\rb", "\u2028", "<", "&", "a b", "${x}", "package://nowhere/x.stl",
           "../../../../x", "/dev/null", "/dev/zero", "/dev/stdin", "2147483648", "-2147483649", "+1", ".5", "5.",
           "00001", "1 1 1", "0.5 0.5 0.5", "-3.14 3.14", "1e-9 1e-9 1e-9", "universe", "world", "root_joint")
#: Attribute names the mutations add (URDF's and MJCF's, and nonsense).
ATTRIBUTES = ("name", "type", "xyz", "rpy", "value", "lower", "upper", "effort", "velocity", "link", "joint",
              "ixx", "iyy", "izz", "ixy", "pos", "quat", "euler", "axis", "range", "limited", "mass",
              "diaginertia", "fullinertia", "ref", "armature", "damping", "class", "childclass", "size",
              "fromto", "density", "gravity", "angle", "file", "ctrlrange", "gear", "frame", "bogus")
#: Element tags the mutations rename elements to.
TAGS = ("link", "joint", "inertial", "mass", "inertia", "origin", "axis", "limit", "parent", "child", "body",
        "geom", "site", "worldbody", "default", "include", "robot", "mujoco", "freejoint", "bogus")
#: Byte strings inserted into serialized files: invalid UTF-8, NUL, markup, a BOM.
BYTES = (b"\xff", b"\xfe\xff", b"\x00", b"\xc3", b"\xed\xa0\x80", b"<", b">", b"&", b"\"", b"'", b"\n", b"\r\n",
         b"<!--", b"]]>", b"\xef\xbb\xbf", b"<x>", b"</robot>", b"</mujoco>", b"&#0;", b"&#x110000;", b"\t")
#: Elements whose attributes are not given garbage: their sizes make MuJoCo allocate
#: (textures, height fields, arenas, replicated bodies), which is resource use, not parsing.
ALLOCATING = frozenset({"texture", "hfield", "size", "composite", "replicate", "flexcomp", "skin", "mesh"})

XML_OPS = ("delete", "duplicate", "move", "swap", "attr_value", "attr_number", "attr_delete", "attr_add",
           "retag", "name_clash", "text")
BYTE_OPS = ("truncate", "insert", "replace", "delete_span", "duplicate_span")
#: One operation is one drawn integer, decoded as (kind, a, b, c): few draws per example.
_operation = st.integers(0, 2**64 - 1)
xml_ops = st.lists(_operation, min_size=1, max_size=4)
byte_ops = st.lists(_operation, min_size=1, max_size=3)
#: A file mutation: tree operations, then (half of the time) byte operations.
mutations = st.tuples(xml_ops, st.one_of(st.just([]), byte_ops))


def decode(operation: int, kinds: tuple) -> tuple:
    """(kind, a, b, c) from one integer: a kind and three 16-bit indices."""
    operation, kind = divmod(operation, len(kinds))
    a, b, c = (operation >> 16 * k & 0xFFFF for k in range(3))
    return kinds[kind], a, b, c


_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")
_SPECIAL = ("0", "-0", "nan", "inf", "-inf", "1e308", "-1e308", "1e-300", "-1")


def mutate_tree(root: ElementTree.Element, ops, skip: frozenset = frozenset()) -> None:
    """Apply XML operations to ``root`` in place (see :data:`XML_OPS`); attributes of
    elements tagged in ``skip`` keep their values."""
    for kind, a, b, c in (decode(op, XML_OPS) for op in ops):
        elements = list(root.iter())
        parents = {child: parent for parent in elements for child in parent}
        element = elements[a % len(elements)]
        parent = parents.get(element)
        keys = sorted(element.attrib)
        if kind == "delete" and parent is not None:
            parent.remove(element)
        elif kind == "duplicate" and parent is not None:
            parent.insert(list(parent).index(element) + 1, copy.deepcopy(element))
        elif kind == "move" and parent is not None:
            target = elements[b % len(elements)]
            if not any(e is target for e in element.iter()):  # not into its own subtree
                parent.remove(element)
                target.append(element)
        elif kind == "swap" and parent is not None and len(parent) > 1:
            siblings = list(parent)
            i, j = siblings.index(element), b % len(siblings)
            siblings[i], siblings[j] = siblings[j], siblings[i]
            parent[:] = siblings
        elif kind == "attr_value" and keys and element.tag not in skip:
            element.set(keys[b % len(keys)], GARBAGE[c % len(GARBAGE)])
        elif kind == "attr_number" and keys and element.tag not in skip:
            key = keys[b % len(keys)]
            numbers = list(_NUMBER.finditer(element.get(key)))
            if numbers:
                match = numbers[c % len(numbers)]
                value = element.get(key)
                element.set(key, value[:match.start()] + _SPECIAL[(c // 7) % len(_SPECIAL)] + value[match.end():])
        elif kind == "attr_delete" and keys:
            del element.attrib[keys[b % len(keys)]]
        elif kind == "attr_add" and element.tag not in skip:
            element.set(ATTRIBUTES[b % len(ATTRIBUTES)], GARBAGE[c % len(GARBAGE)])
        elif kind == "retag" and parent is not None:
            element.tag = TAGS[b % len(TAGS)]
        elif kind == "name_clash":
            named = [e for e in elements if e.get("name") is not None]
            if named:
                element.set("name", named[b % len(named)].get("name"))
        elif kind == "text":
            element.text = GARBAGE[c % len(GARBAGE)]


def mutate_bytes(data: bytes, ops) -> bytes:
    """Apply byte operations (see :data:`BYTE_OPS`): truncation, insertion of
    :data:`BYTES`, replacement of a byte, deletion or duplication of a span."""
    for kind, a, b, c in (decode(op, BYTE_OPS) for op in ops):
        at = a % (len(data) + 1)
        if kind == "truncate":
            data = data[:at]
        elif kind == "insert":
            data = data[:at] + BYTES[b % len(BYTES)] + data[at:]
        elif kind == "replace" and data:
            at %= len(data)
            data = data[:at] + bytes([b % 256]) + data[at + 1:]
        elif kind == "delete_span":
            data = data[:at] + data[at + 1 + c % 64:]
        elif kind == "duplicate_span":
            data = data[:at] + data[at:at + 1 + c % 256] + data[at:]
    return data


def mutated_xml(text: str, mutation, skip: frozenset = frozenset()) -> bytes:
    """A mutated copy of an XML document (comments are dropped by the round trip)."""
    tree_ops, raw_ops = mutation
    root = ElementTree.fromstring(text)
    mutate_tree(root, tree_ops, skip)
    return mutate_bytes(ElementTree.tostring(root, encoding="utf-8"), raw_ops)


def element(tag: str, attributes: dict, children: str = "") -> str:
    """An XML element; numbers and tuples of numbers are written with repr (all digits),
    strings as they are (escaped), None attributes left out."""
    def text(value) -> str:
        return value if isinstance(value, str) else " ".join(repr(float(v)) for v in np.atleast_1d(value))
    written = " ".join(f"{key}={quoteattr(text(value))}" for key, value in attributes.items() if value is not None)
    return f"<{tag} {written}>{children}</{tag}>"


class Digits:
    """Choices decoded from one drawn integer, so that a structure costs one draw and
    hypothesis shrinks all of its choices toward the first one."""

    def __init__(self, value: int):
        self.value = value

    def take(self, base: int) -> int:
        """The next choice in ``range(base)``."""
        self.value, digit = divmod(self.value, base)
        return digit


# TOML

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_key(key: str) -> str:
    return key if _BARE_KEY.match(key) else _toml_string(key)


def _toml_string(text: str) -> str:
    escaped = []
    for char in text:
        if char in '"\\':
            escaped.append("\\" + char)
        elif ord(char) < 0x20 or ord(char) == 0x7F:
            escaped.append(f"\\u{ord(char):04x}")
        else:
            escaped.append(char)
    return '"' + "".join(escaped) + '"'


def toml_value(value) -> str:
    """A TOML inline value: strings, booleans, integers, floats (nan, inf), dates,
    arrays and inline tables."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, (datetime.date, datetime.time)):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"no TOML form for {value!r}")


def toml_document(document: dict) -> str:
    """A TOML file of a dictionary: scalars first, then tables, then arrays of tables."""
    lines = [f"{_toml_key(k)} = {toml_value(v)}" for k, v in document.items()
             if not isinstance(v, dict) and not _is_table_array(v)]
    for key, value in document.items():
        if isinstance(value, dict):
            lines += ["", f"[{_toml_key(key)}]"] + [f"{_toml_key(k)} = {toml_value(v)}" for k, v in value.items()]
        elif _is_table_array(value):
            for entry in value:
                lines += ["", f"[[{_toml_key(key)}]]"] + [f"{_toml_key(k)} = {toml_value(v)}" for k, v in entry.items()]
    return "\n".join(lines) + "\n"


def _is_table_array(value) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


#: TOML values of wrong types for any field.
wrong_types = st.sampled_from([True, False, "x", "1.5", "", [], [[1.0]], ["a"], {"a": 1}, {}, datetime.date(1979, 5, 27),
                               datetime.time(7, 32), [True], [1.0, "a"], 2**63 - 1, -2**63])
nonfinite = st.sampled_from([math.nan, math.inf, -math.inf])
