"""YAML mappings with the line of every key, for error messages that point at the line."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from rhofit.io.errors import InputError

__all__ = ["load_yaml"]


def _convert(node: yaml.Node, lines: dict[tuple, int], prefix: tuple) -> Any:
    if isinstance(node, yaml.MappingNode):
        out = {}
        for key_node, value_node in node.value:
            key = yaml.safe_load(yaml.serialize(key_node))
            lines[prefix + (key,)] = key_node.start_mark.line + 1
            out[key] = _convert(value_node, lines, prefix + (key,))
        return out
    if isinstance(node, yaml.SequenceNode):
        out = []
        for i, item in enumerate(node.value):
            lines[prefix + (i,)] = item.start_mark.line + 1
            out.append(_convert(item, lines, prefix + (i,)))
        return out
    return yaml.safe_load(yaml.serialize(node))


def load_yaml(path: str | Path) -> tuple[Any, dict[tuple, int]]:
    """Parse ``path``; return the data and a map from key paths to 1-based line numbers."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(path, "file not found") from None
    except UnicodeDecodeError as exc:
        raise InputError(path, f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        raise InputError(path, f"invalid YAML: {getattr(exc, 'problem', exc)}", line) from None
    lines: dict[tuple, int] = {}
    data = _convert(node, lines, ()) if node is not None else None
    return data, lines
