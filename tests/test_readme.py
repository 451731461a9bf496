"""The README's Python example runs as written and reaches consensus."""

import pathlib
import re

import numpy as np

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs_and_reaches_consensus(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert blocks, "README.md has no ```python example"
    namespace: dict = {}
    exec(compile(blocks[0], str(README), "exec"), namespace)
    G = np.array(
        [
            a.GetPose(a.GetMyContextFromRoot(namespace["simulator"].get_context()))
            for a in namespace["agents"]
        ]
    )
    R = G[:, :3, :3]
    disagreement = np.linalg.norm(R - R[0], axis=(1, 2)).max()
    assert disagreement < 1e-6, f"README example did not reach consensus: {disagreement}"
    assert "max disagreement" in capsys.readouterr().out


def test_readme_commands_exist():
    text = README.read_text()
    assert "bash run.sh reproduce" in text and "bash run.sh test" in text
    ci = (README.parent / ".ci" / "run").read_text()
    assert "bash run.sh test" in ci
