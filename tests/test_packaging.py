"""The wheel ships every package, template, robot and scenario (pyproject.toml lists them)."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_listed_in_pyproject():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "symosc").rglob("__init__.py")}
    assert found <= listed, f"missing from pyproject packages: {sorted(found - listed)}"
    assert config["package-dir"]["symosc.templates"] == "templates"
    assert config["package-dir"]["symosc.robots"] == "robots"


def test_every_module_imports_first():
    # A user's first import may be any module (``from symosc.hierarchy import stacked_law``):
    # each is imported in a process whose symosc modules are all dropped before it, so an
    # import cycle that only a lucky import order hides fails here.
    import subprocess
    import sys

    modules = sorted(".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
                     for p in (ROOT / "symosc").rglob("*.py"))
    script = ("import importlib, sys\n"
              "failed = []\n"
              f"for name in {modules!r}:\n"
              "    for loaded in [m for m in sys.modules if m == 'symosc' or m.startswith('symosc.')]:\n"
              "        del sys.modules[loaded]\n"
              "    try:\n"
              "        importlib.import_module(name)\n"
              "    except Exception as error:\n"
              "        failed.append(f'{name}: {error}')\n"
              "print('\\n'.join(failed))\n")
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, check=True)
    assert len(modules) > 80
    assert result.stdout.strip() == ""
