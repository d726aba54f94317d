"""The house rules that can be checked mechanically: imports point one way through the packages
(files -> marker data -> batch -> step -> recorder -> files -> plots), the environment is read in
one module only, and no module grows past what a reader takes in."""

import ast
from pathlib import Path

import pytest

from conftest import ROOT

PACKAGE = ROOT / "mdcwarp"

LAYER = {
    "_warp": 0, "model": 0, "data": 0, "result": 0,
    "types": 1, "native": 2, "dynamics": 3, "control": 4,
    "fit": 5, "sim": 6, "baselines": 7, "io": 7, "plot": 7,
    "experiment": 8,
}
"""Layer of each package: a module may import its own package and lower layers only (``fit`` and
``sim`` share a layer and may use each other only in one direction: sim -> fit)."""

ALLOWED_SAME_LAYER = {("sim", "fit")}


def _modules():
    return sorted(p for p in PACKAGE.rglob("*.py"))


def _package(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0].removesuffix(".py") if len(rel.parts) > 1 or rel.stem != "__init__" else ""


def _imported_packages(path: Path):
    """(line, package) of every mdcwarp package a module imports (relative or absolute)."""
    tree = ast.parse(path.read_text())
    depth = len(path.relative_to(PACKAGE).parts) - 1  # folders below mdcwarp/
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:  # relative: climb to mdcwarp/, then the module path
                up = node.level - 1
                if up > depth:
                    continue
                base = list(path.relative_to(PACKAGE).parts[:-1])[: depth - up]
                parts = base + (node.module.split(".") if node.module else [])
                if not parts:  # "from .. import native": the names are packages
                    for alias in node.names:
                        yield node.lineno, alias.name
                    continue
                yield node.lineno, parts[0]
            elif node.module and node.module.split(".")[0] == "mdcwarp" and "." in node.module:
                yield node.lineno, node.module.split(".")[1]
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("mdcwarp."):
                    yield node.lineno, alias.name.split(".")[1]


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_point_one_way(path):
    own = _package(path)
    if own == "":  # mdcwarp/__init__.py re-exports the public API
        return
    for line, pkg in _imported_packages(path):
        pkg = pkg.removesuffix(".py")
        if pkg == own or pkg not in LAYER:
            continue
        ok = LAYER[pkg] < LAYER[own] or (own, pkg) in ALLOWED_SAME_LAYER
        assert ok, f"{path.relative_to(ROOT)}:{line} imports mdcwarp.{pkg} (layer {LAYER[pkg]}) from layer {LAYER[own]}"


def test_environment_read_in_one_module():
    readers = [str(p.relative_to(ROOT)) for p in _modules()
               if "os.environ" in p.read_text() or "getenv" in p.read_text()]
    assert readers == ["mdcwarp/_warp.py"], readers


def test_no_module_past_500_lines():
    long = {str(p.relative_to(ROOT)): n for p in _modules() if (n := len(p.read_text().splitlines())) > 500}
    assert not long, long


def test_the_layering_check_sees_a_back_pointing_import(tmp_path, monkeypatch):
    """The import walk above reports a model module importing the dynamics (it can fail)."""
    fake = PACKAGE / "model" / "_layout_probe.py"
    src = "from ..dynamics import Dynamics\nfrom mdcwarp.sim import Reconstruction\n"
    monkeypatch.setattr(Path, "read_text", lambda self, *a, **k: src if self == fake else Path.read_bytes(self).decode())
    found = [pkg for _, pkg in _imported_packages(fake)]
    assert found == ["dynamics", "sim"]
