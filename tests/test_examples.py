"""The scripts in examples/ run (they are the API's documentation)."""

import runpy
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.py"))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_runs(path, capsys):
    runpy.run_path(str(path), run_name="__main__")
    assert capsys.readouterr().out.strip()


NOTEBOOKS = sorted((Path(__file__).parent.parent / "examples").glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_runs(path, monkeypatch):
    """Each code cell of the example notebooks runs, in order, in one namespace (as a kernel
    would run them top to bottom); the last expression of each cell is evaluated as its output."""
    import ast
    import json

    import matplotlib

    matplotlib.use("Agg")
    monkeypatch.chdir(path.parent)
    namespace: dict = {"__name__": "__main__"}
    outputs = []
    for cell in json.loads(path.read_text())["cells"]:
        if cell["cell_type"] != "code":
            continue
        tree = ast.parse("".join(cell["source"]))
        last = tree.body.pop() if tree.body and isinstance(tree.body[-1], ast.Expr) else None
        exec(compile(tree, f"{path.name} cell", "exec"), namespace)
        if last is not None:
            outputs.append(eval(compile(ast.Expression(last.value), f"{path.name} cell", "eval"),
                                namespace))
    assert outputs and all(o is not None for o in outputs[:-1])
    if path.name == "first_steps.ipynb":  # more damping, smaller first swing and RI
        comparison = namespace["comparison"]
        assert comparison["first_swing_deg"].is_monotonic_decreasing
        assert comparison["relaxation_index"].is_monotonic_decreasing
        assert "completed" in repr(namespace["result"])
