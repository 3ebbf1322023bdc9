"""The loader: the fast path (GeneratedFunction.bind) against the dict call, the dict
call's input checks, and the folders it refuses (changed sources, older generations,
foreign libraries), each with the command that regenerates them. Threads:
test_threads.py."""

from __future__ import annotations

import ctypes
import json
import shutil

import numpy as np
import pytest

import symosc
from symosc.batch import BatchEvaluator
from symosc.benchmarking.states import bench_states
from symosc.errors import InputError
from symosc.robot import load_robot


def test_bound_call_equals_dict_call_and_reuses_arrays(generated):
    controller = generated("panda")
    entry = next(f for f in controller.meta["functions"] if f["role"] == "tau")
    values = bench_states(load_robot("panda"), entry, 5, seed=1)
    arrays = {p["name"]: np.zeros(p["shape"], order="F") for p in entry["inputs"]}
    tau_out = np.zeros((7, 1), order="F")
    bound = controller.tau.bind(tau=tau_out, **arrays)
    assert bound.outputs["tau"] is tau_out
    for i in range(5):
        for name, array in arrays.items():
            array[...] = values[name][i]
        assert bound() == 0
        expected = controller.tau(**{name: value[i] for name, value in values.items()})
        np.testing.assert_array_equal(tau_out[:, 0], expected["tau"])


def test_bind_fills_defaults_and_checks_arrays(generated):
    controller = generated("arm1")
    bound = controller.tau.bind()
    assert bound.inputs["kp1"][0, 0] == controller.tau._defaults["kp1"][0, 0]
    bound.inputs["q"][0] = 0.3
    bound()
    expected = controller.tau(q=[0.3], dq=[0.0], x1_d=bound.inputs["x1_d"][:, 0])
    np.testing.assert_array_equal(bound.outputs["tau"][:, 0], expected["tau"])
    with pytest.raises(TypeError, match="Fortran-contiguous float64"):
        controller.tau.bind(q=np.zeros(1, dtype=np.float32))
    with pytest.raises(TypeError, match="unknown port"):
        controller.tau.bind(nothing=np.zeros(1))


def _panda_state(controller, seed=3):
    entry = next(f for f in controller.meta["functions"] if f["role"] == "tau")
    values = bench_states(load_robot("panda"), entry, 1, seed=seed)
    return {name: value[0] for name, value in values.items()}  # (rows, cols) each


def test_inputs_in_every_accepted_shape_give_the_same_torque(generated):
    """(n,), (n, 1), lists, ints, column-major flat matrices: the (rows, cols) result."""
    tau = generated("panda").tau
    state = _panda_state(generated("panda"))
    expected = tau(**state)["tau"]
    natural = {k: (v[:, 0] if v.shape[1] == 1 else v) for k, v in state.items()}
    np.testing.assert_array_equal(tau(**natural)["tau"], expected)
    as_lists = {k: v.tolist() for k, v in natural.items()}
    np.testing.assert_array_equal(tau(**as_lists)["tau"], expected)
    flat_rotation = dict(natural, R1_d=state["R1_d"].flatten(order="F"))
    np.testing.assert_array_equal(tau(**flat_rotation)["tau"], expected)
    # None for a port with a default is that default.
    omitted = {k: v for k, v in natural.items() if k != "kp1"}
    np.testing.assert_array_equal(tau(**omitted, kp1=None)["tau"], tau(**omitted)["tau"])
    # Integers are numbers: the same torque as their float values.
    whole = dict(natural, kp1=np.rint(natural["kp1"]).astype(int))
    np.testing.assert_array_equal(tau(**whole)["tau"], tau(**dict(whole, kp1=whole["kp1"].astype(float)))["tau"])
    # A 1-DOF robot takes scalars.
    arm = generated("arm1").tau
    np.testing.assert_array_equal(arm(q=0.3, dq=0.0, x1_d=[0.1, 0.2, 0.0])["tau"],
                                  arm(q=[[0.3]], dq=[0.0], x1_d=[[0.1], [0.2], [0.0]])["tau"])


@pytest.mark.parametrize("name, value, message", [
    ("q", np.zeros(6), r"panda_osc_tau: input 'q' has shape \(6,\), expected \(7,\) \(joint configuration"),
    ("q", np.zeros((1, 7)), r"input 'q' has shape \(1, 7\), expected \(7,\)"),
    ("q", np.zeros((1, 1)), r"input 'q' has shape \(1, 1\), expected \(7,\)"),  # no broadcasting
    ("R1_d", np.eye(3)[:, :2], r"input 'R1_d' has shape \(3, 2\), expected \(3, 3\)"),
    ("R1_d", np.zeros(3), r"input 'R1_d' has shape \(3,\), expected \(3, 3\)"),
    ("R1_d", np.eye(3).T.copy().reshape(1, 9), r"input 'R1_d' has shape \(1, 9\)"),
    ("q", "0 0 0 0 0 0 0", r"input 'q' is not an array of real numbers \(dtype <U13\), expected \(7,\)"),
    ("q", None, r"input 'q' is None and has no default, expected \(7,\)"),
    ("q", [0.0] * 6 + [None], r"input 'q' is not an array of real numbers \(dtype object\)"),
    ("q", [0.0, [1.0, 2.0]], r"input 'q' is not an array of numbers \(list\)"),
    ("q", np.zeros(7, dtype=complex), r"input 'q' is not an array of real numbers \(dtype complex128\)"),
])
def test_bad_inputs_name_the_function_port_and_shapes(generated, name, value, message):
    controller = generated("panda")
    state = _panda_state(controller)
    before = controller.tau(**state)["tau"]
    with pytest.raises(InputError, match=message) as caught:
        controller.tau(**dict(state, **{name: value}))
    assert isinstance(caught.value, ValueError) and "\n" not in str(caught.value)
    # Nothing left behind: the next call gives the same torque.
    np.testing.assert_array_equal(controller.tau(**state)["tau"], before)


def test_unknown_and_missing_inputs_are_type_errors(generated):
    tau = generated("panda").tau
    state = _panda_state(generated("panda"))
    with pytest.raises(TypeError, match=r"unknown input\(s\) \['qq'\]"):
        tau(**state, qq=np.zeros(7))
    with pytest.raises(TypeError, match=r"panda_osc_tau: input 'dq' missing, expected \(7,\)"):
        tau(**{k: v for k, v in state.items() if k != "dq"})


def _generated_arm(root):
    folder = symosc.generate("arm1", out=root)
    return folder, json.loads((folder / "meta.json").read_text())


def test_changed_sources_are_refused_with_the_command_that_regenerates_them(tmp_path):
    folder, meta = _generated_arm(tmp_path / "out")
    command = f"`symosc generate arm1 --controller osc --out {tmp_path / 'out'}`"
    symosc.load(folder)  # unchanged: loads
    c_file = folder / "arm1_osc.c"
    c_file.write_text(c_file.read_text().replace("return 0;", "return 0; ", 1))
    with pytest.raises(InputError, match="arm1_osc.c: changed since generation") as caught:
        symosc.load(folder)
    assert str(caught.value).endswith(f"regenerate with {command}")
    # A missing library is not built from them either.
    (folder / meta["library"]).unlink()
    with pytest.raises(InputError, match="changed since generation"):
        symosc.load(folder)
    assert not (folder / meta["library"]).exists()
    # The header too; a deleted source is missing.
    again, _ = _generated_arm(tmp_path / "again")
    (again / "arm1_osc.h").unlink()
    with pytest.raises(InputError, match="arm1_osc.h: missing; regenerate with `symosc generate arm1"):
        symosc.load(again)


def test_folders_without_source_hashes_are_refused(tmp_path, monkeypatch):
    """Older generations (no meta.json ``files``); under ./generated no --out is needed."""
    monkeypatch.chdir(tmp_path)
    folder, meta = _generated_arm("generated")
    del meta["files"]
    (folder / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(InputError, match="no source hashes") as caught:
        symosc.load(folder)
    assert str(caught.value).endswith("regenerate with `symosc generate arm1 --controller osc`")


def test_spec_hash_mismatch_gives_the_command(tmp_path):
    """A library of the same controller built from another spec (here another control
    period) in place of the folder's: refused, with the command."""
    folder, meta = _generated_arm(tmp_path / "out")
    config = tmp_path / "slow.toml"
    config.write_text("[robot]\ncontrol_dt = 0.004\n")
    other = symosc.generate(load_robot("arm1", config=config), out=tmp_path / "other")
    other_hash = json.loads((other / "meta.json").read_text())["spec_sha256"]
    assert other_hash != meta["spec_sha256"]
    shutil.copyfile(other / meta["library"], folder / meta["library"])
    with pytest.raises(InputError) as caught:
        symosc.load(folder)
    assert str(caught.value) == (f"{folder / meta['library']}: spec hash {other_hash[:12]}… does not match "
                                 f"meta.json ({meta['spec_sha256'][:12]}…); regenerate with "
                                 f"`symosc generate arm1 --controller osc --out {tmp_path / 'out'}`")


def test_batch_loader_refuses_changed_sources(tmp_path):
    folder, meta = _generated_arm(tmp_path / "out")
    controller = symosc.load(folder)
    c_file = folder / meta["batch"]["source"]
    c_file.write_bytes(c_file.read_bytes() + b"\n")
    with pytest.raises(InputError, match=r"arm1_osc.c: changed since generation .*`symosc generate arm1"):
        BatchEvaluator(controller, "tau")
    assert not (folder / meta["batch"]["library"]).exists()


def test_a_folder_regenerated_in_this_process_loads_its_new_library(tmp_path):
    """The dynamic loader returns the library first loaded from a path even after the
    file is replaced; the loader must not hand back (or refuse for) the old one."""
    out = tmp_path / "out"
    first = symosc.load(symosc.generate("arm1", out=out))
    config = tmp_path / "slow.toml"
    config.write_text("[robot]\ncontrol_dt = 0.004\n")
    second = symosc.load(symosc.generate(load_robot("arm1", config=config), out=out))
    assert second.folder == first.folder and second.meta["spec_sha256"] != first.meta["spec_sha256"]
    stamp = getattr(second._library, "arm1_osc_spec_sha256")
    stamp.restype = ctypes.c_char_p
    assert stamp().decode() == second.meta["spec_sha256"]
    state = dict(q=[0.2], dq=[0.1], x1_d=[0.1, 0.3, 0.0])
    np.testing.assert_array_equal(second.tau(**state)["tau"], first.tau(**state)["tau"])
