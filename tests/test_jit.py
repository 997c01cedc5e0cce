"""animkit._jit: helpers (compiled without a CPython wrapper) are never named by Python code.

Calling a helper from Python would crash the interpreter, so every place a helper's name
appears in the package, the tests and the benchmarks must lie inside compiled code: a kernel,
a helper, a numba ``njit`` function or an ``@overload`` implementation.
"""

import ast
from pathlib import Path

import numpy as np
import pytest

from animkit._jit import helper, kernel

ROOT = Path(__file__).resolve().parent.parent
_COMPILED = {"kernel", "helper", "njit", "jit", "overload", "register_jitable"}


def _decorator_name(node):
    target = node.func if isinstance(node, ast.Call) else node
    return target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", None)


def _sources():
    for folder in ("animkit", "tests", "benchmarks"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            yield path, ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def _helpers(trees):
    names = set()
    for path, tree in trees:
        if ROOT / "animkit" in path.parents:
            names |= {node.name for node in ast.walk(tree) if isinstance(node, ast.FunctionDef)
                      and any(_decorator_name(d) == "helper" for d in node.decorator_list)}
    return names


def _python_references(tree, names):
    """(line, name) of every use of one of ``names`` outside compiled functions."""
    found = []

    def visit(node, compiled):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for d in node.decorator_list:
                visit(d, compiled)
            compiled = compiled or any(_decorator_name(d) in _COMPILED for d in node.decorator_list)
            for child in node.body:
                visit(child, compiled)
            return
        if not compiled:
            if isinstance(node, ast.Name) and node.id in names:
                found.append((node.lineno, node.id))
            elif isinstance(node, ast.Attribute) and node.attr in names:
                found.append((node.lineno, node.attr))
        for child in ast.iter_child_nodes(node):
            visit(child, compiled)

    visit(tree, False)
    return found


def test_helpers_are_named_only_inside_compiled_code():
    trees = list(_sources())
    names = _helpers(trees)
    assert len(names) > 50  # the shading, visibility, sampling and reduction helpers
    bad = [f"{path.relative_to(ROOT)}:{line} {name}" for path, tree in trees
           for line, name in _python_references(tree, names)]
    assert not bad, "helpers named by Python code (make them kernels): " + ", ".join(bad)


def test_the_check_sees_python_references():
    tree = ast.parse("@helper\ndef h(x):\n    return x\n\n@kernel\ndef k(x):\n    return h(x)\n\n"
                     "def py(x):\n    return h(x) + mod.h(x)\n")
    assert _python_references(tree, {"h"}) == [(10, "h"), (10, "h")]


def test_kernels_call_helpers():
    @helper(_nrt=False)
    def twice(a, i):
        return 2.0 * a[i]

    @kernel
    def total(a):
        s = 0.0
        for i in range(a.shape[0]):
            s += twice(a, i)
        return s

    a = np.arange(5.0)
    assert total(a) == 20.0
    with pytest.raises(TypeError):
        kernel(1.0)  # not a function: numba refuses it, as njit(1.0) does
