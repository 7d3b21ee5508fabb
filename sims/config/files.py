"""Reading scenario files: JSON objects with an optional ``extends`` key for variants.

``"extends": "headon.json"`` makes a file a variant of another one (the path is relative to the file that
names it): the base is read first (recursively, so chains work), then the variant's keys are merged into it.
Objects merge key by key, every other value (numbers, strings, lists such as ``obstacles``) replaces the
base's. A cycle (a file that extends itself, directly or through others) is an error.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from sims.config.validate import ScenarioError

EXTENDS = "extends"


def merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``override`` merged in: nested objects key by key, other values replaced (new dict)."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object as a dict; a key given twice is an error (JSON keeps the last one silently)."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ScenarioError(key, "key given twice in one object")
        out[key] = value
    return out


def read_scenario(path: Path | str) -> dict[str, Any]:
    """The JSON object of ``path`` with its ``extends`` chain resolved (the result has no ``extends`` key).

    Raises
    ------
    ScenarioError
        The file is missing, not a JSON object or has a key twice in one object; ``extends`` is not a
        string; or the chain has a cycle.
    """
    return _read(Path(path).resolve(), ())


def _read(path: Path, chain: tuple[Path, ...]) -> dict[str, Any]:
    if path in chain:
        cycle = " -> ".join(p.name for p in (*chain[chain.index(path):], path))
        raise ScenarioError(EXTENDS, f"cycle {cycle}", str(path), file=str(chain[-1]))
    try:
        data = json.loads(path.read_text(), object_pairs_hook=_unique_keys)
    except FileNotFoundError:
        where = {"file": str(chain[-1])} if chain else {}
        raise ScenarioError(EXTENDS if chain else "", "scenario file not found", str(path), **where) from None
    except ScenarioError as e:
        raise ScenarioError(e.path, e.problem, file=str(path)) from None
    except json.JSONDecodeError as e:
        raise ScenarioError("", f"not valid JSON ({e})", file=str(path)) from None
    if not isinstance(data, dict):
        raise ScenarioError("", "a scenario file must hold a JSON object", type(data).__name__,
                            file=str(path))
    parent = data.pop(EXTENDS, None)
    if parent is None:
        return data
    if not isinstance(parent, str):
        raise ScenarioError(EXTENDS, "must be a file name (relative to this file)", parent, file=str(path))
    return merge(_read((path.parent / parent).resolve(), (*chain, path)), data)
