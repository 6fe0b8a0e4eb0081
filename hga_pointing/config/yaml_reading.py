"""The strict YAML reading the loaders share.

A loader for the unique-key check (PyYAML keeps the last of two equal keys),
:class:`_Where` (a file and a key path, for error messages) and the
validators of one node (``_mapping``, ``_check_keys``, ``_number``,
``_integer``, ``_boolean``, ``_choice``), each raising
:class:`~hga_pointing.errors.ConfigError` as ``<file>: <key path>: <message>``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from hga_pointing.errors import ConfigError


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses a mapping key given twice (PyYAML keeps the last)."""


def _construct_unique_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
    seen: set[Any] = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicated key {key!r}", key_node.start_mark
            )
        seen.add(key)
    mapping: dict[Any, Any] = loader.construct_mapping(node, deep=deep)
    return mapping


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_unique_mapping)


def _read_yaml(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: malformed YAML: {exc}") from exc


@dataclass(frozen=True)
class _Where:
    """A file and a key path inside it, for error messages."""

    file: str
    keys: str = ""

    def child(self, key: object) -> _Where:
        return _Where(self.file, f"{self.keys}.{key}" if self.keys else str(key))

    def item(self, index: int) -> _Where:
        return _Where(self.file, f"{self.keys}[{index}]")

    def error(self, message: str) -> ConfigError:
        return ConfigError(f"{self.file}: {self.keys or '<top level>'}: {message}")


def _mapping(node: Any, where: _Where) -> Mapping[Any, Any]:
    if not isinstance(node, Mapping):
        raise where.error(f"must be a mapping, got {_describe(node)}")
    return node


def _check_keys(
    node: Mapping[Any, Any], where: _Where, required: Iterable[str], optional: Iterable[str] = ()
) -> None:
    required = tuple(required)
    allowed = required + tuple(optional)
    for key in node:
        if key not in allowed:
            raise where.child(key).error(f"unknown key (allowed: {', '.join(allowed)})")
    for key in required:
        if key not in node:
            raise where.child(key).error("missing required key")


def _describe(value: Any) -> str:
    return f"{type(value).__name__} {value!r}"


def _number(
    node: Any,
    where: _Where,
    *,
    minimum: float | None = None,
    maximum: float | None = None,
    exclusive_minimum: bool = False,
) -> float:
    """A finite real number (int accepted, bool refused) inside the given range."""
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise where.error(f"must be a number, got {_describe(node)}")
    value = float(node)
    if not math.isfinite(value):
        raise where.error(f"must be finite, got {node!r}")
    if minimum is not None:
        if exclusive_minimum and not value > minimum:
            raise where.error(f"must be > {minimum:g}, got {node!r}")
        if not exclusive_minimum and not value >= minimum:
            raise where.error(f"must be >= {minimum:g}, got {node!r}")
    if maximum is not None and not value <= maximum:
        raise where.error(f"must be <= {maximum:g}, got {node!r}")
    return value


def _integer(node: Any, where: _Where, *, minimum: int | None = None) -> int:
    if not isinstance(node, int) or isinstance(node, bool):
        raise where.error(f"must be an integer, got {_describe(node)}")
    if minimum is not None and node < minimum:
        raise where.error(f"must be >= {minimum}, got {node!r}")
    return node


def _boolean(node: Any, where: _Where) -> bool:
    if not isinstance(node, bool):
        raise where.error(f"must be true or false, got {_describe(node)}")
    return node


def _choice(node: Any, where: _Where, choices: Iterable[str]) -> str:
    choices = tuple(choices)
    if not isinstance(node, str) or node not in choices:
        raise where.error(f"must be one of {' | '.join(choices)}, got {node!r}")
    return node


def _top_level(path: Path) -> tuple[Mapping[Any, Any], _Where]:
    where = _Where(str(path))
    return _mapping(_read_yaml(path), where), where
