"""The architecture of DESIGN.md holds: import contracts, package exports, small files."""

import ast
import importlib
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
PACKAGES = ("explorer", "planners", "robots", "sim")
#: DESIGN.md's layers inside explorer, highest first.
LAYERS = ["cli", "evaluation | grasping", "io", "strategies", "runtime", "sweeping", "map"]
MAX_LINES = 450


def _lint_imports() -> str:
    exe = Path(sys.executable).with_name("lint-imports")
    found = str(exe) if exe.exists() else shutil.which("lint-imports")
    if found is None:
        pytest.fail("import-linter is missing: install the dev extra (pip install -e '.[dev]')")
    return found


def _contracts() -> list[dict]:
    doc = tomllib.loads((ROOT / "pyproject.toml").read_text())
    return doc["tool"]["importlinter"]["contracts"]


def test_import_contracts_are_kept():
    r = subprocess.run([_lint_imports(), "pyproject.toml"], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"{len(_contracts())} kept, 0 broken" in r.stdout


def test_the_contracts_say_what_design_says():
    by_type: dict[str, list[dict]] = {}
    for c in _contracts():
        by_type.setdefault(c["type"], []).append(c)
    (layers,) = by_type["layers"]
    assert layers["containers"] == ["explorer"] and layers["layers"] == LAYERS
    forbidden = {tuple(c["source_modules"]): set(c["forbidden_modules"])
                 for c in by_type["forbidden"] if not c.get("allow_indirect_imports")}
    assert forbidden[("robots",)] == {"sim", "planners", "explorer"}
    assert forbidden[("sim",)] == {"planners", "explorer"}
    assert forbidden[("planners",)] == {"sim", "explorer"}
    # the agent's side never touches the simulator: no pybullet, no World, no placed objects
    simulator = forbidden[("explorer.strategies", "planners")]
    assert simulator == {"pybullet", "sim.world", "sim.objects"}
    (acyclic,) = by_type["acyclic_siblings"]
    assert set(acyclic["ancestors"]) == set(PACKAGES)


def test_strategies_and_planners_never_read_the_worlds_objects():
    """No code on the agent's side names a World or reads an ``.objects`` attribute."""
    offenders = []
    for top in (ROOT / "explorer" / "strategies", ROOT / "planners"):
        for path in sorted(top.rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if (isinstance(node, ast.Attribute) and node.attr == "objects") or (
                        isinstance(node, ast.Name) and node.id == "World"):
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert offenders == []


def _isort(name: str) -> tuple[int, str]:
    """The order ruff and isort give ``__all__``: CONSTANTS, then Classes, then functions."""
    return (0 if name.isupper() else 1 if name[0].isupper() else 2, name)


def _packages() -> list[str]:
    out = []
    for top in PACKAGES:
        for init in sorted((ROOT / top).rglob("__init__.py")):
            out.append(".".join(init.relative_to(ROOT).parent.parts))
    return out


@pytest.mark.parametrize("name", _packages())
def test_every_exported_name_exists_and_the_list_is_sorted(name):
    module = importlib.import_module(name)
    exported = getattr(module, "__all__", None)
    if exported is None:
        assert name in ("explorer.cli",) or not any(
            not k.startswith("_") for k in vars(module)), f"{name} exports without __all__"
        return
    assert list(exported) == sorted(exported, key=_isort), f"{name}.__all__ is not sorted"
    missing = [n for n in exported if not hasattr(module, n)]
    assert not missing, f"{name}.__all__ names what it does not have: {missing}"


def test_importing_explorer_stays_light():
    code = ("import sys, explorer; heavy = {'pybullet', 'ompl', 'numba', 'pinocchio', 'trimesh'}; "
            "print(sorted(heavy & set(sys.modules)))")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


def test_no_source_file_is_too_long_to_read_in_one_sitting():
    long = {str(p.relative_to(ROOT)): n for top in PACKAGES for p in (ROOT / top).rglob("*.py")
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, long
