"""The README's Python example runs as written (matplotlib stood in for by a
recorder, so that the tests need no plotting library)."""

import re
import shutil
import sys
import types

import magswarm
from conftest import REPO


def readme_example():
    text = (REPO / "README.md").read_text()
    section = text.split("\n## Python\n", 1)[1].split("\n## ", 1)[0]
    (code,) = re.findall(r"```python\n(.*?)```", section, re.S)
    return code


def test_the_readme_example_runs(route, tmp_path, monkeypatch, capsys):
    code = readme_example()
    assert len(code.strip().splitlines()) <= 10
    calls = []
    pyplot = types.ModuleType("matplotlib.pyplot")
    pyplot.__getattr__ = lambda name: lambda *a, **k: calls.append((name, a))
    matplotlib = types.ModuleType("matplotlib")
    matplotlib.pyplot = pyplot
    monkeypatch.setitem(sys.modules, "matplotlib", matplotlib)
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", pyplot)
    d, log, _ = route
    shutil.copy(d / "route.csv", tmp_path / "route.csv")
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})
    assert capsys.readouterr().out.startswith("vector pass ")
    (plotted,) = [a for name, a in calls if name == "plot"]
    assert plotted[0].shape == plotted[1].shape == log["t_s"].shape
    assert ("savefig", ("heading.png",)) in calls
    assert magswarm.load_params(tmp_path / "params.json").method == "vector"
