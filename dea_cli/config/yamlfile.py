"""Reading the YAML a user writes (configs, batch files, model sections): safe, size-limited, and strict about
duplicate keys (YAML lets the last one win silently; a config must not)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from ..errors import ConfigError
from ..limits import MAX_CONFIG_BYTES, MAX_YAML_DEPTH, MAX_YAML_VALUES

__all__ = ["load_yaml", "read_text"]


if TYPE_CHECKING:
    _BASE = yaml.SafeLoader
else:  # libyaml's parser where PyYAML was built with it (its wheels are): a config loads in 3 ms, not 20
    _BASE = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_OPEN = (yaml.MappingStartEvent, yaml.SequenceStartEvent)
_CLOSE = (yaml.MappingEndEvent, yaml.SequenceEndEvent)


class _UniqueKeyLoader(_BASE):
    """The safe loader, refusing a mapping that gives one key twice."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            line = key_node.start_mark.line + 1
            if not isinstance(key, str | int | float | bool) and key is not None:
                raise ConfigError(f"line {line}: a key must be a name or a number, not {type(key).__name__}")
            if key in seen:
                raise ConfigError(f"line {line}: key {key!r} given twice (first on line {seen[key]}); give it once")
            seen[key] = line
        return super().construct_mapping(node, deep=deep)


def _check_expanded(data: Any) -> None:
    """Refuse data that expand to more than the limit of values (aliases ``*name`` repeat what their anchor holds:
    a few can nest into billions, or refer to themselves)."""
    stack, count = [data], 0
    while stack:
        node = stack.pop()
        count += 1
        if count > MAX_YAML_VALUES:
            raise ConfigError(
                f"expands to more than {MAX_YAML_VALUES} values (aliases *name repeat what their anchor holds)"
            )
        if isinstance(node, dict):
            stack.extend(node.values())
        elif isinstance(node, list):
            stack.extend(node)


def _check_depth(text: str) -> None:
    """Refuse text whose nodes nest deeper than the limit, from its parser's events (before a node is composed:
    the composer recurses once per level)."""
    depth = 0
    for event in yaml.parse(text, Loader=_BASE):
        if isinstance(event, _CLOSE):
            depth -= 1
        elif isinstance(event, yaml.NodeEvent):  # a mapping, a sequence, a scalar or an alias: one level more
            if depth + 1 > MAX_YAML_DEPTH:
                line = event.start_mark.line + 1 if event.start_mark is not None else "?"
                raise ConfigError(f"line {line}: nested more than {MAX_YAML_DEPTH} levels (a config needs under ten)")
            depth += isinstance(event, _OPEN)


def load_yaml(text: str, source: str) -> Any:
    """Parse YAML text from ``source`` (a file name, or an option) with duplicate keys refused."""
    if len(text.encode()) > MAX_CONFIG_BYTES:
        raise ConfigError(
            f"{source}: {len(text.encode()) / 1e6:.1f} MB; a YAML input may be at most {MAX_CONFIG_BYTES // 1024} KiB"
        )
    try:
        _check_depth(text)
        data = yaml.load(text, Loader=_UniqueKeyLoader)
        _check_expanded(data)
        return data
    except ConfigError as e:
        raise ConfigError(f"{source}: {e}") from None
    except yaml.YAMLError as e:
        raise ConfigError(f"{source}: not valid YAML: {e}") from None
    except UnicodeEncodeError as e:  # a lone surrogate (from an undecodable byte of a command line): no text
        ch, at = ord(e.object[e.start]), e.start
        raise ConfigError(f"{source}: not valid YAML: unacceptable character #x{ch:04x} at position {at}") from None
    except RecursionError:
        raise ConfigError(f"{source}: nested too deeply to be a config (lists or mappings inside each other)") from None


def read_text(path: Path, source: str) -> str:
    """The text of a YAML file, refused (before reading it all) when it is larger than the limit."""
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise ConfigError(f"{source}: no such file") from None
    except OSError as e:
        raise ConfigError(f"{source}: cannot read ({e})") from None
    if size > MAX_CONFIG_BYTES:
        raise ConfigError(f"{source}: {size / 1e6:.1f} MB; a YAML input may be at most {MAX_CONFIG_BYTES // 1024} KiB")
    try:
        return path.read_text()
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as e:
        raise ConfigError(f"{source}: cannot read ({e})") from None
