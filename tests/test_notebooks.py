"""Execute every notebook in notebooks/ headless (nbclient) with the current interpreter's kernel.

The kernel spec "python3" is pointed at ``sys.executable`` through a temporary ``JUPYTER_PATH``
(searched before the user and system kernel folders), so a fresh venv whose python is not the
system one runs the notebooks with its own packages. Notebooks are committed without outputs.
"""

import json
import os
import sys
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
TIME_LIMIT = 120.0
"""Seconds per notebook (each is designed to run in well under a minute)."""


@pytest.fixture(scope="module")
def kernel_env(tmp_path_factory):
    """A ``python3`` kernel spec launching ``sys.executable``, first on JUPYTER_PATH."""
    root = tmp_path_factory.mktemp("jupyter")
    spec = root / "kernels" / "python3"
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(
        json.dumps(
            {
                "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
                "display_name": f"Python 3 ({sys.executable})",
                "language": "python",
            }
        )
    )
    saved = {key: os.environ.get(key) for key in ("JUPYTER_PATH", "MPLBACKEND")}
    os.environ["JUPYTER_PATH"] = os.pathsep.join(
        [str(root), *([saved["JUPYTER_PATH"]] if saved["JUPYTER_PATH"] else [])]
    )
    os.environ["MPLBACKEND"] = "Agg"
    yield root
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


def test_notebooks_exist_without_outputs():
    names = [path.stem for path in NOTEBOOKS]
    assert names == [
        "01_build_a_diagram",
        "02_formation",
        "03_switching_sampled_noisy",
        "04_monte_carlo",
        "05_representations",
        "06_your_own_law",
        "07_linearization",
        "08_live_meshcat",
    ]
    for path in NOTEBOOKS:
        book = nbformat.read(path, as_version=4)
        nbformat.validate(book)
        for cell in book.cells:
            if cell.cell_type == "code":
                assert cell.outputs == [], f"{path.name}: committed with outputs"
                assert cell.execution_count is None, f"{path.name}: committed with counts"


def test_kernel_spec_uses_this_interpreter(kernel_env):
    from jupyter_client.kernelspec import KernelSpecManager

    spec = KernelSpecManager().get_kernel_spec("python3")
    assert spec.argv[0] == sys.executable


@pytest.mark.notebook
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[path.stem for path in NOTEBOOKS])
def test_notebook_executes(path, kernel_env, tmp_path):
    book = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        book,
        kernel_name="python3",
        timeout=TIME_LIMIT,
        resources={"metadata": {"path": str(tmp_path)}},
    )
    start = time.perf_counter()
    client.execute()
    elapsed = time.perf_counter() - start
    errors = [
        output
        for cell in book.cells
        if cell.cell_type == "code"
        for output in cell.outputs
        if output.get("output_type") == "error"
    ]
    assert not errors
    assert elapsed < TIME_LIMIT, f"{path.name} took {elapsed:.1f} s"
