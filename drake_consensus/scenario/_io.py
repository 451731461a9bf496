"""Loading and dumping scenarios: YAML files or text through Drake's ``yaml_load_typed``.

Unknown keys, wrong types and malformed YAML are ``ValueError``s naming the file (or
``<text>``); dotted overrides (``{"law.kind": "first_relative"}``) are nested and loaded on top
of the scenario with the same type checks.
"""

import copy
import os
import pathlib

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed

from ._schema import Scenario


def _looks_like_path(value) -> bool:
    if isinstance(value, os.PathLike):
        return True
    if not isinstance(value, str):
        return False
    if "\n" in value:
        return False
    return os.path.isfile(value) or value.endswith((".yaml", ".yml"))


def _nest(overrides: dict) -> dict:
    """``{"a.b": 1, "c": 2}`` -> ``{"a": {"b": 1}, "c": 2}`` with arrays as (nested) lists."""
    nested: dict = {}
    for key, value in overrides.items():
        parts = str(key).split(".")
        node = nested
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ValueError(f"overrides: {key!r} conflicts with another override")
        node[parts[-1]] = _plain(value)
    return nested


def _plain(value):
    """``value`` with numpy arrays and scalars (also inside lists and dicts) as Python ones."""
    if isinstance(value, np.ndarray | np.generic):
        return value.tolist()
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _yaml_load(schema, *, source: str, data=None, filename=None, defaults=None):
    try:
        if filename is not None:
            return yaml_load_typed(schema=schema, filename=filename, defaults=defaults)
        return yaml_load_typed(schema=schema, data=data, defaults=defaults)
    except Exception as error:  # yaml parse errors, RuntimeError (unknown keys, types), ValueError
        message = " ".join(str(error).split())
        raise ValueError(f"{source}: invalid scenario: {message}") from error


def load_scenario(path_or_text, overrides=None, *, validate: bool = True) -> Scenario:
    """Load a ``Scenario`` from a YAML file (a path) or YAML text, then validate it.

    ``overrides`` is a dict of dotted key paths (``{"seed": 3, "law.kind": "first_relative"}``)
    or YAML text, applied on top of the loaded scenario with the same type checks. Unknown keys,
    wrong types and malformed YAML raise ``ValueError`` naming the file (or ``<text>``).
    """
    if isinstance(path_or_text, Scenario):
        scenario = copy.deepcopy(path_or_text)
        source = "<scenario>"
    elif _looks_like_path(path_or_text):
        path = pathlib.Path(path_or_text)
        source = str(path)
        if not path.is_file():
            raise ValueError(f"{source}: scenario file not found")
        scenario = _yaml_load(Scenario, source=source, filename=str(path))
    elif isinstance(path_or_text, str):
        source = "<text>"
        if not path_or_text.strip():
            scenario = Scenario()
        else:
            scenario = _yaml_load(Scenario, source=source, data=path_or_text)
    else:
        raise ValueError(
            "path_or_text: expected a path, YAML text or a Scenario, got "
            f"{type(path_or_text).__name__}"
        )
    if overrides:
        if isinstance(overrides, dict):
            text = yaml.safe_dump(_nest(overrides))
        elif isinstance(overrides, str):
            text = overrides
        else:
            raise ValueError(
                f"overrides: expected a dict or YAML text, got {type(overrides).__name__}"
            )
        scenario = _yaml_load(
            Scenario, source=f"{source} (overrides)", data=text, defaults=copy.deepcopy(scenario)
        )
    if validate:
        scenario.validate()
    return scenario


def dump_scenario(scenario: Scenario, path=None) -> str:
    """YAML text of ``scenario`` (written to ``path`` too when given)."""
    text = scenario.to_yaml()
    if path is not None:
        pathlib.Path(path).write_text(text)
    return text
