"""Every URDF that example-robot-data ships: generated, and checked against Pinocchio.

Each file is loaded as ``symosc generate FILE.urdf --no-build`` loads it (fixed base,
default task: the last frame a joint moves, the rows its joints move independently), its
``osc`` controller is built and its C rendered and written. The libraries are not
compiled: the 64 compilations took 323 s here (tiago_dual's 153 k lines alone 86 s), on
top of the ~90 s this test takes. The ``opspace`` function that is emitted is then
evaluated by CasADi at
three seeded random states (q inside the joint limits, clipped to ±π, by
``pin.randomConfiguration`` after ``pin.seed``; v ~ U(−1, 1)) and compared with Pinocchio:
M with ``crba``, h with ``rnea(q, v, 0)``, g with ``computeGeneralizedGravity`` and the
task Jacobian with ``computeFrameJacobian`` (LOCAL_WORLD_ALIGNED), each to a relative
error (Frobenius) of 1e-10.

The files symosc refuses are listed with their one-line reason, and each refusal is
confirmed independently: Pinocchio's M is singular, the link's tensor has a negative
eigenvalue, the model has no joint, or Pinocchio cannot parse the file.

Run as a script (``python tests/robots/test_example_robot_data.py``) for the table of
every file: status, DOF, worst relative error, seconds; with ``--cli`` it runs
``symosc generate FILE --no-build`` per file and counts generated / exit 2 / crash.
"""

from __future__ import annotations

import json
import sys
import time
import xml.etree.ElementTree as ElementTree

import numpy as np
import pinocchio as pin
import pytest

from symosc._paths import example_robot_data_dir
from symosc.codegen.render import render, write_folder
from symosc.controllers import build_controller
from symosc.errors import InputError
from symosc.robot import load_robot

ROOT = example_robot_data_dir()
URDFS = sorted(str(p.relative_to(ROOT)) for p in ROOT.rglob("*.urdf"))
STATES = 3
TOLERANCE = 1e-10
#: Files refused with exit 2, and the reason their one line gives.
REFUSED = {
    "hector_description/robots/quadrotor_base.urdf": "the model has no moving joint",
    "iris_description/robots/iris_simple.urdf": "the model has no moving joint",
    "ur_description/urdf/ur3.urdf": "No link elements found",  # a xacro leftover: no <link>, no name
    # Massless finger joints (mimic tags, independent joints in Pinocchio's model):
    "romeo_description/urdf/romeo.urdf": "joint 'LFinger21' (revolute) moves no inertia",
    "romeo_description/urdf/romeo_laas_small.urdf":
        "link 'LHipPitch_link': inertia tensor is not positive semi-definite",
}


def relative(a: np.ndarray, b: np.ndarray) -> float:
    """‖a − b‖ / ‖b‖ (Frobenius); 0 when both are exactly zero."""
    a, b = np.asarray(a, dtype=float).reshape(np.shape(b)), np.asarray(b, dtype=float)
    error = float(np.linalg.norm(a - b))
    return error / float(np.linalg.norm(b)) if error else 0.0


def random_states(model: pin.Model, count: int, seed: int):
    """``count`` (q, v): q uniform inside the limits clipped to ±π, v ~ U(−1, 1)."""
    pin.seed(seed)
    rng = np.random.default_rng(seed)
    lower = np.maximum(model.lowerPositionLimit, -np.pi)
    upper = np.minimum(model.upperPositionLimit, np.pi)
    return [(pin.randomConfiguration(model, lower, upper), rng.uniform(-1.0, 1.0, model.nv)) for _ in range(count)]


def check_urdf(relative_path: str, out) -> dict:
    """Generate one URDF's controller into ``out`` and compare its ``opspace`` with Pinocchio.

    Returns:
        ``{"nv", "worst": {quantity: worst relative error}, "folder", "prefix",
        "functions"}``: the generated folder, its C prefix and function names.
    """
    robot = load_robot(ROOT / relative_path)
    spec = build_controller(robot, "osc")
    folder = write_folder(render(spec), out / robot.name / "osc", build=False)
    opspace = next(f for f in spec.functions if f.role == "opspace")
    task = robot.tasks[0]
    model, data = robot.model, robot.model.createData()
    frame = model.getFrameId(task.frame)
    worst = {"M": 0.0, "h": 0.0, "g": 0.0, "J": 0.0}
    for q, v in random_states(model, STATES, seed=0):
        values = opspace.function(q=q, dq=v)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        expected = {"M": M, "h": pin.rnea(model, data, q, v, np.zeros(model.nv)),
                    "g": pin.computeGeneralizedGravity(model, data, q),
                    "J": np.reshape(pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED),
                                    (6, model.nv))[list(task.rows)]}
        got = {"M": values["M"], "h": values["h"], "g": values["g"], "J": values["J1"]}
        for name in worst:
            worst[name] = max(worst[name], relative(np.asarray(got[name]), expected[name]))
    return {"nv": robot.nv, "worst": worst, "folder": folder, "prefix": spec.prefix,
            "functions": [f.name for f in spec.functions]}


def confirm_refusal(relative_path: str, message: str) -> None:
    """An independent reason for a refusal, from Pinocchio or the file itself."""
    path = ROOT / relative_path
    if "No link elements found" in message:  # the file itself: no <link> at all
        assert not list(ElementTree.parse(path).getroot().iter("link"))
        return
    model = pin.buildModelFromUrdf(str(path))
    if "no moving joint" in message:
        assert model.nv == 0
    elif "moves no inertia" in message:
        name = message.split("'")[1]
        column = model.idx_vs[model.getJointId(name)]
        for q, _ in random_states(model, STATES, seed=0):
            M = pin.crba(model, model.createData(), q)
            M = np.triu(M) + np.triu(M, 1).T
            assert M[column, column] <= 1e-15 * np.abs(M).max()  # that joint moves no inertia
            assert np.linalg.eigvalsh(M)[0] <= 1e-15 * np.linalg.eigvalsh(M)[-1]
    else:
        link = message.split("'")[1]
        inertia = next(e for e in ElementTree.parse(path).getroot().iter("link") if e.get("name") == link)
        values = [float(inertia.find("inertial/inertia").get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")]
        ixx, ixy, ixz, iyy, iyz, izz = values
        tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        assert np.linalg.eigvalsh(tensor)[0] < -1e-3 * np.linalg.eigvalsh(tensor)[-1]


def test_the_sweep_covers_the_shipped_files():
    assert len(URDFS) == 69 and set(REFUSED) < set(URDFS)


@pytest.mark.slow
@pytest.mark.parametrize("urdf", URDFS)
def test_example_robot_data_urdf(urdf, tmp_path):
    if urdf in REFUSED:
        with pytest.raises(InputError) as error:
            check_urdf(urdf, tmp_path)
        message = str(error.value)
        assert "\n" not in message and str(ROOT / urdf) in message and REFUSED[urdf] in message
        confirm_refusal(urdf, REFUSED[urdf])
        return
    result = check_urdf(urdf, tmp_path)
    assert result["nv"] >= 1
    meta = json.loads((result["folder"] / "meta.json").read_text())
    assert meta["robot"]["nv"] == result["nv"] and [f["name"] for f in meta["functions"]] == result["functions"]
    source = (result["folder"] / f"{result['prefix']}.c").read_text()
    assert all(name in source for name in result["functions"])
    assert max(result["worst"].values()) <= TOLERANCE, result["worst"]


def cli_status(urdf: str, out) -> tuple[str, str]:
    """``symosc generate FILE --no-build`` as a user runs it: ("generated" | "exit 2" |
    "crash" | "exit N", last stderr line)."""
    import subprocess

    result = subprocess.run([sys.executable, "-m", "symosc.cli", "generate", str(ROOT / urdf), "--no-build",
                             "--out", str(out)], capture_output=True, text=True)
    lines = result.stderr.strip().splitlines()
    if result.returncode == 0:
        return "generated", ""
    if any(line.startswith("Traceback") for line in lines):
        return "crash", lines[-1]
    return ("exit 2" if result.returncode == 2 else f"exit {result.returncode}"), lines[-1] if lines else ""


def main(argv: list[str]) -> None:
    """Print every file's status, DOF, worst relative error and seconds.

    ``--cli`` runs the ``symosc`` command per file instead (status and message only);
    with ``PYTHONPATH`` set to another checkout it measures that version.
    """
    import tempfile
    from pathlib import Path

    counts, worst_all = {}, 0.0
    with tempfile.TemporaryDirectory() as out:
        for urdf in URDFS:
            start = time.perf_counter()
            if "--cli" in argv:
                status, line = cli_status(urdf, out)
            else:
                try:
                    result = check_urdf(urdf, Path(out))
                    status, worst = "generated", max(result["worst"].values())
                    worst_all = max(worst_all, worst)
                    line = f"nv={result['nv']:3d} worst={worst:.2e}"
                except InputError as error:
                    status, line = "exit 2", str(error).split(": ", 1)[-1]
            counts[status] = counts.get(status, 0) + 1
            print(f"{status:9s} {time.perf_counter() - start:5.1f}s {urdf}: {line}", flush=True)
    print(counts, "" if "--cli" in argv else f"worst relative error {worst_all:.2e}")


if __name__ == "__main__":
    main(sys.argv[1:])
