"""The package's import direction: scenarios -> models -> cosim / analysis / design.

Each subpackage of ``orchestration`` has a layer; a module may import its own subpackage and
the subpackages of lower layers, never a higher one (README, "Layout").  The check reads the
imports of every module with ``ast``, so it also sees imports inside functions.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "orchestration"
LAYER = {"cosim": 0, "analysis": 0, "design": 0, "models": 1, "scenarios": 2, "__main__": 3}


def _subpackage(module: str) -> str | None:
    """``orchestration.cosim.master`` -> ``cosim``; None for modules outside the package."""
    parts = module.split(".")
    if parts[0] != "orchestration":
        return None
    return parts[1] if len(parts) > 1 else ""


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, subpackage) of every ``orchestration`` import in ``path``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}:{node.lineno}: relative import"
            sub = _subpackage(node.module or "")
            if sub == "":  # from orchestration import cosim, ...
                found += [(node.lineno, alias.name) for alias in node.names]
            elif sub is not None:
                found.append((node.lineno, sub))
        elif isinstance(node, ast.Import):
            found += [(node.lineno, s) for a in node.names
                      if (s := _subpackage(a.name)) not in (None, "")]
    return found


def _modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if p.name != "__init__.py"
                  or p.parent != PACKAGE)


def _layer_of(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def test_every_module_belongs_to_a_layer():
    strays = [str(p.relative_to(PACKAGE)) for p in _modules() if _layer_of(p) not in LAYER]
    assert strays == [], f"modules outside the layers {sorted(LAYER)}: {strays}"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_import_from_a_higher_layer(path):
    own = _layer_of(path)
    bad = [f"line {line}: {own} imports {sub}" for line, sub in _imports(path)
           if sub in LAYER and sub != own and LAYER[sub] > LAYER[own]]
    assert bad == []


def test_the_check_sees_a_violation(tmp_path):
    """The rule itself: a model importing a scenario is reported (guards the parser)."""
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from orchestration.scenarios import sweep\n"
                   "from orchestration import scenarios\n")
    assert sorted(_imports(bad)) == [(2, "scenarios"), (3, "scenarios")]
