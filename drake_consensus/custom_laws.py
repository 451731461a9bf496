"""References to a researcher's own kinematic law, resolved once per process.

A custom law is named by ``laws.LawSpec(kind="custom", function=reference)`` and evaluated by
the same entry point as the paper's laws (``laws.evaluate_law``, which every controller calls).
Its function has the signature ``f(G, edges) -> twists``:

- ``G``: ``(n, 4, 4)`` poses of all agents (``X_WBi``), in formation coordinates
  ``G~_i = G_i G_i*^-1`` when a formation is set, exactly as the built-in laws see them; with
  noisy measurements the rotation blocks may not be rotations (``lie.project_to_rotation``
  projects them);
- ``edges``: the :class:`~drake_consensus.edges.EdgeList` the law is evaluated over (all edges
  in the swarm form, ``edges.neighbourhood(i)`` in the per-agent controller of agent i);
- returns ``(n, 6)`` body twists ``[omega_i; v_i]`` (rad/s, m/s, expressed in F_i). Rows of
  agents that receive no edge are not used.

A law written as a sum over the edges (``edges.weighted_sum`` of per-edge values) gives the same
row i, bit for bit, over all edges and over ``edges.neighbourhood(i)``, so both diagram forms
agree to the last bit.

A reference is one of

- ``"package.module:function_name"``: the module is imported (``sys.path`` as usual);
- ``"path/to/file.py:function_name"``: the file is loaded (a relative path is taken from the
  current directory when the reference is first resolved);
- a name given to :func:`register_law` (for notebooks).

``function_name`` may be dotted (``"module:Class.method"``). References are resolved once and
cached per process (a changed file is not reloaded).
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
import zlib
from collections.abc import Callable
from pathlib import Path

__all__ = ["register_law", "resolve_law_function"]

_REGISTERED: dict[str, Callable] = {}
"""Functions given to :func:`register_law`, by name."""

_RESOLVED: dict[str, Callable] = {}
"""Imported functions, by reference (file references by absolute path)."""


def register_law(name: str, function: Callable) -> None:
    """Make ``function`` available as the custom-law reference ``name``.

    ``name`` is a non-empty string without ``":"`` (those are module and file references);
    registering a name again replaces its function. For notebooks and interactive work:
    registrations live in this process only, so worker processes spawned by a Monte Carlo
    campaign do not see them; campaigns with workers need a module or file reference.
    """
    if not isinstance(name, str) or not name or ":" in name:
        raise ValueError(f"a custom law name must be a non-empty string without ':', got {name!r}")
    if not callable(function):
        raise ValueError(
            f"the custom law {name!r} must be a callable f(G, edges) -> twists, got "
            f"{type(function).__name__}: {function!r}"
        )
    _REGISTERED[name] = function


def resolve_law_function(reference: str, *, key: str = "function") -> Callable:
    """The callable a custom-law reference names (module, file or registered name).

    Raises ValueError naming ``key`` (the setting that holds the reference, e.g.
    ``"law.function"``), the reference and what went wrong (the import error is chained).
    """
    if not isinstance(reference, str) or not reference:
        raise ValueError(
            f"{key} must name the custom law, 'package.module:function', "
            f"'path/to/file.py:function' or a name given to laws.register_law, got {reference!r}"
        )
    if reference in _REGISTERED:
        return _REGISTERED[reference]
    source, sep, name = reference.rpartition(":")
    if not sep or not source or not name:
        raise ValueError(
            f"{key}: {reference!r} is neither a registered custom law (registered: "
            f"{sorted(_REGISTERED)}) nor a reference 'package.module:function' or "
            "'path/to/file.py:function'"
        )
    is_file = source.endswith(".py")
    # Looked up on every evaluation: a key without a filesystem call first (a relative file
    # reference is relative to the current directory), then the resolved path.
    fast_key = reference if not is_file or Path(source).is_absolute() else (os.getcwd(), reference)
    function = _RESOLVED.get(fast_key)
    if function is not None:
        return function
    cache_key = f"{Path(source).resolve()}:{name}" if is_file else reference
    if cache_key in _RESOLVED:
        _RESOLVED[fast_key] = _RESOLVED[cache_key]
        return _RESOLVED[cache_key]
    try:
        module = _load_file(source) if is_file else importlib.import_module(source)
    except Exception as error:
        what = "load the file" if is_file else "import the module"
        raise ValueError(
            f"{key}: cannot {what} {source!r} of the custom law {reference!r}: "
            f"{type(error).__name__}: {error}"
        ) from error
    function = module
    for part in name.split("."):
        try:
            function = getattr(function, part)
        except AttributeError as error:
            raise ValueError(
                f"{key}: {source!r} has no attribute {name!r} (the custom law {reference!r})"
            ) from error
    if not callable(function):
        raise ValueError(
            f"{key}: {reference!r} names a {type(function).__name__}, expected a callable "
            "f(G, edges) -> twists"
        )
    _RESOLVED[cache_key] = _RESOLVED[fast_key] = function
    return function


def _load_file(source: str):
    """The module executed from the Python file ``source`` (relative to the current directory)."""
    path = Path(source).resolve()
    if not path.is_file():
        raise FileNotFoundError(f"no such file: {path}")
    module_name = f"drake_consensus_custom_law_{zlib.crc32(str(path).encode()):08x}"
    spec = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module  # as an import would (dataclasses, pickling need it)
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[module_name]
        raise
    return module
