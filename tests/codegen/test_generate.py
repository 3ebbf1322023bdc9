"""Generated folders: contract files, determinism, golden files, hash check, atomicity."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

import symosc
from conftest import BUILTIN
from symosc.codegen.render import render
from symosc.controllers import build_controller
from symosc.errors import InputError
from symosc.robot import load_robot

GOLDEN = Path(__file__).resolve().parents[2] / "generated"


@pytest.mark.parametrize("name", BUILTIN)
def test_committed_generated_code_is_up_to_date(name):
    """Regenerating a built-in robot reproduces generated/<robot>/osc/ byte for byte."""
    files = render(build_controller(load_robot(name), "osc"))
    folder = GOLDEN / name / "osc"
    for file_name, text in files.items():
        committed = (folder / file_name).read_text()
        assert committed == text, f"{folder / file_name} is stale: run `symosc generate {name}`"


def test_generate_twice_is_byte_identical(tmp_path):
    first = symosc.generate("pantilt", out=tmp_path / "a")
    second = symosc.generate("pantilt", out=tmp_path / "b")
    for file_name in ("pantilt_osc.c", "pantilt_osc.h", "meta.json"):
        assert (first / file_name).read_bytes() == (second / file_name).read_bytes()


def test_meta_json_contract(tmp_path):
    folder = symosc.generate("panda", out=tmp_path)
    meta = json.loads((folder / "meta.json").read_text())
    for key in ("symosc_version", "spec_sha256", "tools", "robot", "controller", "library", "functions"):
        assert key in meta
    assert set(meta["robot"]) >= {"name", "source_sha256", "nq", "nv", "joint_names", "task_frames"}
    assert meta["robot"]["joint_names"] == [f"panda_joint{i}" for i in range(1, 8)]
    roles = {f["role"]: f for f in meta["functions"]}
    assert set(roles) == {"tau", "opspace"}
    for function in meta["functions"]:
        assert [p["name"] for p in function["inputs"][:2]] == ["q", "dq"]
        for port in function["inputs"] + function["outputs"]:
            assert set(port) >= {"name", "shape", "doc"}
    assert (folder / meta["library"]).is_file()
    text = (folder / "meta.json").read_text() + (folder / "panda_osc.c").read_text()
    assert str(tmp_path) not in text and "/work" not in text and "/root" not in text
    header = (folder / "panda_osc.c").read_text()[:1200]
    assert "DO NOT EDIT" in header and meta["spec_sha256"] in header and symosc.__version__ in header


def test_generated_c_is_allocation_free_and_stateless():
    """No heap allocation and no mutable static storage in the generated code."""
    text = (GOLDEN / "panda" / "osc" / "panda_osc.c").read_text()
    assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", text)
    for line in text.splitlines():
        if line.lstrip().startswith("static") and "(" not in line:
            assert "const" in line, line  # only constant tables are static


def test_library_with_mismatching_hash_is_refused(tmp_path):
    folder = symosc.generate("arm1", out=tmp_path / "arm1")
    other = symosc.generate("pantilt", out=tmp_path / "pantilt")
    meta = json.loads((folder / "meta.json").read_text())
    # Another controller's library in place of this one's: refused.
    shutil.copyfile(other / json.loads((other / "meta.json").read_text())["library"], folder / meta["library"])
    with pytest.raises(InputError, match="not a symosc library"):
        symosc.load(folder)
    # Same library, meta.json edited to another hash: refused with the hash message.
    folder2 = symosc.generate("arm1", out=tmp_path / "again")
    meta2 = json.loads((folder2 / "meta.json").read_text())
    meta2["spec_sha256"] = "0" * 64
    (folder2 / "meta.json").write_text(json.dumps(meta2))
    with pytest.raises(InputError, match="does not match meta.json"):
        symosc.load(folder2)


def test_failed_generation_leaves_previous_folder_intact(tmp_path, monkeypatch):
    folder = symosc.generate("arm1", out=tmp_path)
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    monkeypatch.setenv("CC", "/nonexistent/cc")
    monkeypatch.setenv("SYMOSC_CACHE", str(tmp_path / "empty-cache"))
    with pytest.raises(InputError, match="no C compiler"):
        symosc.generate("arm1", out=tmp_path)
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    assert sorted(p.name for p in (tmp_path / "arm1").iterdir()) == ["osc"]
