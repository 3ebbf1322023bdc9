"""Contract 2: every function of a generated library loads with casadi.external and
gives the same outputs as symosc's own loader."""

import json

import casadi as ca
import numpy as np

import symosc
from conftest import random_state


def test_every_function_loads_with_casadi_external(tmp_path):
    folder = symosc.generate("pa10", "mrosc", out=tmp_path)
    meta = json.loads((folder / "meta.json").read_text())
    controller = symosc.load(folder)
    robot = symosc.load_robot("pa10")
    rng = np.random.default_rng(31)
    q, dq = random_state(robot.model, rng)
    for spec in meta["functions"]:
        external = ca.external(spec["name"], str(folder / meta["library"]))
        values = {p["name"]: rng.uniform(0.5, 1.5, p["shape"]) for p in spec["inputs"]}
        values.update(q=q, dq=dq)
        outputs = external(*[np.reshape(values[p["name"]], p["shape"], order="F") for p in spec["inputs"]])
        outputs = outputs if isinstance(outputs, (list, tuple)) else [outputs]
        ours = controller.functions[spec["name"]](**values)
        for port, value in zip(spec["outputs"], outputs):
            assert np.array_equal(np.asarray(value).reshape(ours[port["name"]].shape), ours[port["name"]]), port["name"]
