"""The README's Python section works as written (issue #19): its first ```python block runs
from the repository root unchanged, and each line it annotates with a printed value
(`print(...)  # value`) prints that value."""

import ast
import contextlib
import io
import os
import re

import pytest


def _python_section(readme: str) -> str:
    start = readme.index("\n## Python\n")
    end = readme.index("\n## ", start + 1)
    return readme[start:end]


def _first_python_block(section: str) -> str:
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match, "the README's Python section has no ```python block"
    return match.group(1)


def _printed_claims(block: str) -> list:
    """The values the block's `print(...)  # value` lines say they print, in order."""
    claims = []
    for line in block.splitlines():
        if line.startswith("print(") and "#" in line:
            claims.append(line.split("#", 1)[1].strip())
    return claims


def test_the_readme_python_block_runs_as_written(repo, plugin_library):
    # The block names target/release/cl1_matern: make sure the library is there.
    plugin_library("cl1_matern")
    block = _first_python_block(_python_section((repo / "README.md").read_text()))
    claims = _printed_claims(block)
    assert claims, "the block annotates no printed value, so nothing would be checked"
    out = io.StringIO()
    cwd = os.getcwd()
    os.chdir(repo)
    try:
        with contextlib.redirect_stdout(out):
            namespace = {}
            exec(compile(block, "README.md (## Python)", "exec"), namespace)
    finally:
        os.chdir(cwd)
    printed = out.getvalue().splitlines()
    assert len(printed) == len(claims), (printed, claims)
    for shown, claim in zip(printed, claims):
        assert ast.literal_eval(shown) == ast.literal_eval(claim), (shown, claim)
    # What the block's comments say of its values.
    report = namespace["results"].to_dict()
    assert report["runs_per_mode"] == 2 and report["seed"] == 5
    assert len(namespace["rows"]) == 2 * len(report["modes"])
    W, dW = namespace["W"], namespace["dW"]
    assert W.shape == (3, 4, 4) and dW.shape == (3, 4, 4, 4)
    mean, std, grad = namespace["mean"], namespace["std"], namespace["grad"]
    assert mean.shape == (5,) and std.shape == (5,) and grad.shape == (5, 2)
    plan = namespace["plan"]
    for key in ("times", "states", "inputs"):
        assert key in plan


if __name__ == "__main__":
    raise SystemExit(pytest.main([__file__, "-q"]))
