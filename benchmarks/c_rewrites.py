"""Rewrites of the generated C that keep its bits: do they make the scalar torque faster?

Run:  python benchmarks/c_rewrites.py [ROBOT] [--rounds N]   (default panda, 4 rounds)

Generates the robot's ``osc`` controller (scalar code: a robot without mirrored subtrees)
and times its ``tau`` from the C loop of ``symosc.benchmarking.timing`` on the same 64
states, for the file as generated and for three rewrites of its straight-line body, in
interleaved rounds (lowest and median round median):

- **greedy order**: the same statements in a list schedule that, among the ready ones,
  emits first the statement that ends the most live ranges (shorter live ranges, fewer
  register spills);
- **pairs, one operand free**: each binary statement is paired with a later one of the
  same operation (within 40 statements, operands defined before the first) into one 2-lane
  operation (GNU vector extension), where at least one operand pair needs no lane insert
  (both constants, or an existing pair in lane order);
- **pairs, any**: the same, pairing also where both operand pairs must be built.

Each lane computes the same operation on the same operands, so every variant's torque must
equal the original's bit for bit (checked). The outcome on the Panda is in docs/benchmarks.md
("Where the time goes"): reordering gains a few per cent, pairing without lane-consistent
graphs loses, because inserts and extracts cost more than the operations saved.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import tempfile
from pathlib import Path

import numpy as np

from symosc.benchmarking.states import bench_states, resolve_robot
from symosc.benchmarking.timing import time_c_loop
from symosc.codegen.render import render, write_folder
from symosc.controllers import build_controller

OPERAND = r"(\(-?[0-9.]+(?:e[+-]?\d+)?\)|-?[0-9.]+(?:e[+-]?\d+)?|t\d+|x\d+\[\d+\]|sc\d+\[\d\])"
BINARY = re.compile(r"^  const casadi_real (t\d+) = " + OPERAND + r"([*+\-/])" + OPERAND + r";\n$")
DEFINITION = re.compile(r"^\s*(?:const casadi_real (t\d+) = |casadi_real (sc\d+)\[2\];)")
NAME = re.compile(r"\b(t\d+|sc\d+)\b")


def split_body(source: str, function: str = "casadi_f0") -> tuple[str, list[str], str]:
    """(head, statements, tail) of the straight-line body of ``function``."""
    start = source.index(f"static int {function}(")
    marker = "(void)iw; (void)w; (void)mem;\n"
    body = source.index(marker, start) + len(marker)
    end = source.index("  return 0;\n}", body)
    return source[:body], source[body:end].splitlines(keepends=True), source[end:]


def defined_name(line: str) -> str | None:
    match = DEFINITION.match(line)
    return (match.group(1) or match.group(2)) if match else None


def greedy_order(lines: list[str]) -> tuple[list[str], int]:
    """List schedule: of the ready statements, the one ending the most live ranges first."""
    index = {name: k for k, line in enumerate(lines) if (name := defined_name(line))}
    deps = [sorted({index[u] for u in NAME.findall(line) if u in index and u != defined_name(line)})
            for line in lines]
    users = [set() for _ in lines]
    for k, ds in enumerate(deps):
        for j in ds:
            users[j].add(k)
    remaining = [len(u) for u in users]
    waiting = [len(d) for d in deps]
    ready, order = [k for k, w in enumerate(waiting) if w == 0], []
    while ready:
        best = max(ready, key=lambda k: (sum(remaining[j] == 1 for j in deps[k]) - (defined_name(lines[k]) is not None),
                                         -k))
        ready.remove(best)
        order.append(best)
        for j in deps[best]:
            remaining[j] -= 1
        for u in users[best]:
            waiting[u] -= 1
            if waiting[u] == 0:
                ready.append(u)
    return [lines[k] for k in order], 0


def paired(lines: list[str], minimum_score: int, window: int = 40) -> tuple[list[str], int]:
    """Greedy 2-lane pairing of binary statements (see the module docstring)."""
    index = {name: k for k, line in enumerate(lines) if (name := defined_name(line))}
    parsed = [BINARY.match(line) for line in lines]
    pair_of, out, used, pairs = {}, [], [False] * len(lines), 0

    def defined_before(operand: str) -> int:
        match = NAME.match(operand)
        return index.get(match.group(1), -1) if match else -1

    def lane_pair(x: str, y: str) -> str | None:
        if x in pair_of and y in pair_of and pair_of[x] == (pair_of[y][0], 0) and pair_of[y][1] == 1:
            return pair_of[x][0]
        return None

    def constant(x: str) -> bool:
        return NAME.match(x) is None and not x.startswith("x")

    for k, line in enumerate(lines):
        if used[k]:
            continue
        used[k] = True
        if parsed[k] is None:
            out.append(line)
            continue
        name, a, op, b = parsed[k].groups()
        best, best_score = None, -1
        for j in range(k + 1, min(len(lines), k + 1 + window)):
            if used[j] or parsed[j] is None or parsed[j].group(3) != op:
                continue
            _, a2, _, b2 = parsed[j].groups()
            if max(defined_before(a2), defined_before(b2)) >= k:
                continue
            score = sum(lane_pair(x, y) is not None or (constant(x) and constant(y)) for x, y in ((a, a2), (b, b2)))
            if score >= minimum_score and score > best_score:
                best, best_score = j, score
        if best is None:
            out.append(line)
            continue
        used[best] = True
        name2, a2, _, b2 = parsed[best].groups()
        vector = f"p{name[1:]}"
        left = lane_pair(a, a2) or f"((symosc_pair){{{a}, {a2}}})"
        right = lane_pair(b, b2) or f"((symosc_pair){{{b}, {b2}}})"
        out.append(f"  const symosc_pair {vector} = {left}{op}{right};\n"
                   f"  const casadi_real {name} = {vector}[0];\n  const casadi_real {name2} = {vector}[1];\n")
        pair_of[name], pair_of[name2] = (vector, 0), (vector, 1)
        pairs += 1
    return out, pairs


VARIANTS = {
    "as generated": None,
    "greedy order": greedy_order,
    "pairs, one operand free": lambda lines: paired(lines, 1),
    "pairs, any": lambda lines: paired(lines, 0),
}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("robot", nargs="?", default="panda")
    parser.add_argument("--rounds", type=int, default=4)
    options = parser.parse_args()
    robot = resolve_robot(options.robot)
    spec = build_controller(robot, "osc")
    if spec.functions[0].lanes is not None:
        raise SystemExit(f"{options.robot}: its torque is 2-lane code; these rewrites read scalar code only")
    with tempfile.TemporaryDirectory(prefix="symosc-rewrites-") as tmp:
        files = render(spec)
        original = write_folder(files, Path(tmp) / "as_generated" / spec.prefix, build=False)
        meta = json.loads(files["meta.json"])
        entry = meta["functions"][0]
        states = bench_states(robot, entry)
        source = (original / f"{spec.prefix}.c").read_text()
        runs, reference = {}, None
        for label, rewrite in VARIANTS.items():
            folder, pairs = original, 0
            if rewrite is not None:
                folder = Path(tmp) / label.replace(" ", "_").replace(",", "") / spec.prefix
                shutil.copytree(original, folder)
                head, lines, tail = split_body(source)
                lines, pairs = rewrite(lines)
                head = head.replace("static int casadi_f0(",
                                    "typedef double symosc_pair __attribute__((vector_size(16)));\n"
                                    "static int casadi_f0(", 1)
                (folder / f"{spec.prefix}.c").write_text(head + "".join(lines) + tail)
            keep = Path(tmp) / f"keep{len(runs)}"
            keep.mkdir()
            result = time_c_loop(folder, meta, entry, states, repeats=9, keep=keep)
            tau = result["outputs"]["tau"]
            reference = tau if reference is None else reference
            runs[label] = (result["rerun"], [result["median_ns"]], bool(np.array_equal(tau, reference)), pairs)
        for _ in range(options.rounds - 1):
            for rerun, times, *_ in runs.values():
                times.append(rerun()[0])
    binary = sum(BINARY.match(line) is not None for line in split_body(source)[1])
    print(f"{options.robot} osc tau: {binary} binary statements")
    print("| variant | 2-lane pairs | tau ns (lowest) | median | torque bits equal |")
    print("|---|---:|---:|---:|---|")
    for label, (_, times, equal, pairs) in runs.items():
        print(f"| {label} | {pairs} | {min(times):.0f} | {np.median(times):.0f} | {'yes' if equal else 'NO'} |")


if __name__ == "__main__":
    main()
