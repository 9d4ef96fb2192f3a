"""YAML mappings with the line of every key, for error messages that point at the line."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from rhofit.io.errors import InputError
from rhofit.io.tables import read_text_checked

__all__ = ["load_yaml"]


def _lines(node: yaml.Node, keys: yaml.SafeLoader, lines: dict[tuple, int], prefix: tuple):
    """Record the 1-based line of every key and list item below ``node``."""
    if isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            key = keys.construct_object(key_node, deep=True)
            lines[prefix + (key,)] = key_node.start_mark.line + 1
            _lines(value_node, keys, lines, prefix + (key,))
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            lines[prefix + (i,)] = item.start_mark.line + 1
            _lines(item, keys, lines, prefix + (i,))


def load_yaml(path: str | Path) -> tuple[Any, dict[tuple, int]]:
    """Parse ``path``; return the data and a map from key paths to 1-based line numbers."""
    path = Path(path)
    text = read_text_checked(path)
    lines: dict[tuple, int] = {}
    loader = None
    keys = yaml.SafeLoader("")
    try:
        loader = yaml.SafeLoader(text)
        node = loader.get_single_node()
        if node is None:
            return None, lines
        _lines(node, keys, lines, ())
        data = loader.construct_document(node)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        raise InputError(
            path, f"invalid YAML: {getattr(exc, 'problem', None) or exc}", line
        ) from None
    except TypeError as exc:  # e.g. a list used as a key
        raise InputError(path, f"invalid YAML: {exc}") from None
    finally:
        if loader is not None:
            loader.dispose()
        keys.dispose()
    return data, lines
