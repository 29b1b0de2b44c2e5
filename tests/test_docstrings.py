"""Every public function of the analysis and of the API says what it takes and gives, in
numpydoc's sections, as python-control does (issue 27; core)."""

import ast
import inspect
from pathlib import Path

import pytest

import quadsil
from helpers.cli import REPO

ANALYSIS = sorted((REPO / "run_analysis").glob("*.py"))


def public_functions(tree: ast.Module):
    """(name, node) of the module's public functions and its public classes' methods."""
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and not node.name.startswith("_"):
            yield node.name, node
        elif isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
            for item in node.body:
                if isinstance(item, ast.FunctionDef) and not item.name.startswith("_"):
                    yield f"{node.name}.{item.name}", item


def missing_sections(node: ast.FunctionDef) -> list[str]:
    """What the docstring lacks: a docstring; Parameters naming each parameter; Returns."""
    doc = ast.get_docstring(node)
    if not doc:
        return ["a docstring"]
    if any(isinstance(d, ast.Name) and d.id == "property" for d in node.decorator_list):
        return []  # a property: its one line says what it is
    args = [a.arg for a in node.args.args + node.args.kwonlyargs if a.arg not in ("self", "cls")]
    args += [a.arg for a in (node.args.vararg, node.args.kwarg) if a is not None]
    lacking = []
    if args:
        listed = parameter_names(doc)
        if listed is None:
            lacking.append("Parameters")
        else:
            lacking += [f"parameter {a}" for a in args if a not in listed]
    returns = node.returns
    gives = returns is not None and not (isinstance(returns, ast.Constant) and returns.value is None)
    if gives and "Returns\n-------" not in doc and "Yields\n------" not in doc:
        lacking.append("Returns")
    return lacking


def parameter_names(doc: str) -> set[str] | None:
    """The names a Parameters section lists ("a : int", "noise, controller : str"); None
    without the section."""
    if "Parameters\n----------" not in doc:
        return None
    lines = doc.split("Parameters\n----------\n", 1)[1].splitlines()
    names = set()
    for line, after in zip(lines, lines[1:] + [""]):
        if after.startswith("---"):
            break  # the next section's title
        if line and not line[0].isspace():
            names.update(n.strip().lstrip("*") for n in line.split(" : ")[0].split(","))
    return names


@pytest.mark.parametrize("path", ANALYSIS, ids=lambda p: p.stem)
def test_every_public_analysis_function_has_numpydoc_sections(path: Path):
    tree = ast.parse(path.read_text())
    gaps = {name: lacking for name, node in public_functions(tree)
            if (lacking := missing_sections(node))}
    assert not gaps, gaps


def test_every_function_of_the_python_api_has_numpydoc_sections():
    from quadsil import api
    names = set(quadsil.__all__) | {"Signals"}  # the methods Run and Simulation share
    gaps = {name: lacking for path in Path(inspect.getfile(api)).parent.glob("*.py")
            for name, node in public_functions(ast.parse(path.read_text()))
            if name.split(".")[0] in names and (lacking := missing_sections(node))}
    assert not gaps, gaps


def test_the_check_reads_a_section_as_numpydoc_writes_it():
    good = ast.parse('def f(a: int, *, b=1) -> int:\n    """Do.\n\n    Parameters\n    ----------\n'
                     '    a : int\n        A.\n    b : int, optional\n        B.\n\n'
                     '    Returns\n    -------\n    int\n        It.\n    """\n').body[0]
    assert missing_sections(good) == []
    bad = ast.parse('def f(a, b) -> int:\n    """Do.\n\n    Parameters\n    ----------\n'
                    '    a : int\n        A.\n    """\n').body[0]
    assert missing_sections(bad) == ["parameter b", "Returns"]
