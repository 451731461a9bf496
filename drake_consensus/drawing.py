"""Block diagrams as Graphviz text and images, deterministic and with short class names.

:func:`diagram_dot` is Drake's ``System.GetGraphvizString`` with two changes: the class of a
Python leaf system is its short name (``KinematicAgent``, not
``drake_consensus.systems.kinematic_agent.KinematicAgent_[float]``), and the numeric ids Drake
gives systems (process-wide counters, so they depend on what was built before) are renumbered
in order of appearance and the edges (listed in memory order) are sorted, so the same diagram
always gives the same text and the same image.
:func:`render` writes it with Graphviz's ``dot``; :func:`diagram_svg` renders it through
``pydot`` (a Drake dependency) for notebooks, at a width that fits a notebook cell.
"""

from __future__ import annotations

import pathlib
import re
import shutil
import subprocess
import warnings

import pydot

__all__ = ["FORMATS", "NOTEBOOK_WIDTH", "diagram_dot", "diagram_svg", "render", "short_class_names"]

FORMATS = ("svg", "png", "pdf", "dot")
"""Output formats of :func:`render` (``dot``: the Graphviz text itself)."""

NOTEBOOK_WIDTH = 9.5
"""Largest width [inches] of :func:`diagram_svg` drawings (about a notebook cell's width)."""

_QUALIFIED = re.compile(r"<B>(?:[A-Za-z_]\w*\.)*([A-Za-z_]\w*?)(?:_\[[^\]<]*\])?</B>")
_IDS = re.compile(r"\b(cluster|s|_)(\d+)(?=\b|diagram|subsystems|inputs|outputs|_)")


def short_class_names(dot_text: str) -> str:
    """Drop the module path and the scalar-type suffix of class labels (``a.b.Class_[float]``
    -> ``Class``); the system names (``name=agent_0``) stay."""
    return _QUALIFIED.sub(r"<B>\1</B>", dot_text)


def _renumber(dot_text: str) -> str:
    """Replace Drake's system ids by 0, 1, 2, ... in order of first appearance."""
    numbers: dict[str, int] = {}

    def replace(match: re.Match) -> str:
        number = numbers.setdefault(match.group(2), len(numbers))
        return f"{match.group(1)}{number}"

    return _IDS.sub(replace, dot_text)


def diagram_dot(system, *, max_depth: int = 1) -> str:
    """Deterministic Graphviz text of a Drake ``System`` with short class names.

    Args:
        system: a ``Diagram`` (or leaf system).
        max_depth: how many levels of nested diagrams are expanded (``>= 0``).
    """
    if isinstance(max_depth, bool) or not isinstance(max_depth, int) or max_depth < 0:
        raise ValueError(f"max_depth must be an integer >= 0, got {max_depth!r}")
    return _sort_edges(_renumber(short_class_names(system.GetGraphvizString(max_depth=max_depth))))


_EDGE = re.compile(r"^\S+ -> \S+.*$")


def _edge_key(line: str):
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", line)]


def _sort_edges(dot_text: str) -> str:
    """Sort each run of consecutive edge lines (Drake lists them in pointer order)."""
    lines, out, run = dot_text.split("\n"), [], []
    for line in lines:
        if _EDGE.match(line):
            run.append(line)
            continue
        out.extend(sorted(run, key=_edge_key))
        run = []
        out.append(line)
    out.extend(sorted(run, key=_edge_key))
    return "\n".join(out)


def render(dot_text: str, path, *, fmt: str | None = None) -> pathlib.Path:
    """Write ``dot_text`` to ``path`` as ``fmt`` (default: the suffix; one of :data:`FORMATS`).

    Raises:
        ValueError: an unknown format, or ``dot`` missing or failing (with its message).
    """
    path = pathlib.Path(path)
    fmt = (fmt or path.suffix.lstrip(".") or "svg").lower()
    if fmt not in FORMATS:
        raise ValueError(f"format {fmt!r} (of {str(path)!r}) is not one of {list(FORMATS)}")
    if fmt == "dot":
        path.write_text(dot_text)
        return path
    dot = shutil.which("dot")
    if dot is None:
        raise ValueError(
            "Graphviz 'dot' was not found on PATH (install graphviz, e.g. apt-get install "
            "graphviz); write the Graphviz text (.dot) instead"
        )
    completed = subprocess.run(
        [dot, f"-T{fmt}", "-o", str(path)], input=dot_text.encode(), capture_output=True
    )
    if completed.returncode != 0:
        message = " ".join(completed.stderr.decode(errors="replace").split())
        raise ValueError(f"dot failed on {str(path)!r}: {message}")
    return path


def diagram_svg(system, *, max_depth: int = 1, width: float = NOTEBOOK_WIDTH) -> str:
    """SVG text of :func:`diagram_dot` through pydot, scaled down to at most ``width`` inches.

    In a notebook: ``IPython.display.SVG(drawing.diagram_svg(diagram))``.
    """
    if not width > 0:
        raise ValueError(f"width must be a positive number of inches, got {width!r}")
    text = diagram_dot(system, max_depth=max_depth)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # pydot's use of old pyparsing names
        (graph,) = pydot.graph_from_dot_data(text)
    graph.set_size(f'"{float(width):g},{3 * float(width):g}"')
    return graph.create_svg().decode()
