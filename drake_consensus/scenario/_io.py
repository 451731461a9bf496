"""Loading and dumping scenarios: YAML files or text through Drake's ``yaml_load_typed``.

Unknown keys (with the key path and a "did you mean"), keys given twice, wrong types and
malformed YAML are ``ValueError``s naming the file (or ``<text>``); dotted overrides
(``{"law.kind": "first_relative"}``) are nested and loaded on top of the scenario with the same
type checks. An empty document is the default scenario.
"""

import copy
import dataclasses
import difflib
import os
import pathlib
import typing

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


def _check_keys(text: str, source: str, schema) -> bool:
    """Raise ``ValueError`` on a key given twice in one mapping (YAML keeps the last silently)
    and on a key the schema does not have (naming its path, with a "did you mean").

    Returns whether the document has any content (False: empty or only comments).
    """
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as error:
        message = " ".join(str(error).split())
        raise ValueError(f"{source}: invalid scenario: {message}") from error
    stack = [(root, "", schema)]
    while stack:
        node, path, cls = stack.pop()
        if isinstance(node, yaml.MappingNode):
            fields = (
                {f.name: f.type for f in dataclasses.fields(cls)}
                if dataclasses.is_dataclass(cls)
                else None
            )
            seen: dict = {}
            for key_node, value_node in node.value:
                key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
                name = f"{path}.{key}" if path else str(key)
                line = key_node.start_mark.line + 1
                if key is None:
                    continue
                if key in seen:
                    raise ValueError(
                        f"{source}: duplicate key {name!r} (lines {seen[key]} and {line}); give "
                        "each key once"
                    )
                seen[key] = line
                if fields is not None and key not in fields:
                    close = difflib.get_close_matches(key, list(fields), n=1)
                    hint = f"; did you mean {close[0]!r}?" if close else ""
                    where = f"keys of {path}" if path else "top-level keys"
                    raise ValueError(
                        f"{source}: unknown key {name!r} (line {line}){hint} ({where}: "
                        f"{sorted(fields)})"
                    )
                stack.append((value_node, name, _field_schema(fields, key)))
        elif isinstance(node, yaml.SequenceNode):
            stack.extend((item, f"{path}[{k}]", cls) for k, item in enumerate(node.value))
    return root is not None


def _field_schema(fields, key):
    """The dataclass of a field's value (or of its list items), else None."""
    if fields is None:
        return None
    kind = fields[key]
    if dataclasses.is_dataclass(kind):
        return kind
    args = typing.get_args(kind) if typing.get_origin(kind) is list else ()
    return args[0] if args and dataclasses.is_dataclass(args[0]) else None


def _yaml_load(schema, *, source: str, data=None, filename=None, defaults=None):
    text = pathlib.Path(filename).read_text() if filename is not None else data
    if not _check_keys(text, source, schema):
        # An empty document (file or text): every key keeps its default, as a missing key does.
        return copy.deepcopy(defaults) if defaults is not None else schema()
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
    keys given twice, wrong types and malformed YAML raise ``ValueError`` naming the file (or
    ``<text>``). An empty document (an empty or comment-only file, ``""``) is the default
    scenario: every key keeps its default, as a missing key does.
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
