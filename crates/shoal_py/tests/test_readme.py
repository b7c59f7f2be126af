"""The README's Python example runs as printed and docks (on the vehicle's own estimates)."""

import os
import re


def test_the_readme_docking_loop_docks(root):
    text = (root / "README.md").read_text()
    section = text[text.index("\n## Python\n") :]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    namespace = {}
    cwd = os.getcwd()
    os.chdir(root)  # the example opens worlds/docking.toml from the repository root
    try:
        exec(compile(code, "README.md (Python section)", "exec"), namespace)
    finally:
        os.chdir(cwd)
    summary = namespace["summary"]
    assert summary["success"], summary["reason"]
    assert summary["lateral_error_at_mouth_m"] < 0.15
    assert namespace["sim"].truth("remus")["docking"]["captured"]
    assert len(namespace["trajectory"]["t"]) > 50
