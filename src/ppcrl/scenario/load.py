"""Loading scenarios: built-in names or TOML files, dotted overrides, one-line errors."""

import re
import tomllib
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w
from pydantic import ValidationError

from ppcrl.errors import ScenarioError
from ppcrl.scenario.schema import Scenario

Overrides = Mapping[str, Any] | Sequence[str] | None


def builtin_names() -> list[str]:
    """The scenarios shipped with the package.

    Returns
    -------
    list of str
        Their names, sorted (each loads with `load_scenario(name)`).
    """
    files = resources.files("ppcrl").joinpath("scenarios")
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))


#: nesting deeper than this (tables and arrays) is more than any schema holds
MAX_DEPTH = 16


def _depth(obj: Any, limit: int = MAX_DEPTH) -> int:
    """Nesting depth of TOML data, counting no further than `limit` + 1."""
    if limit < 0 or not isinstance(obj, dict | list):
        return 0
    items = obj.values() if isinstance(obj, dict) else obj
    return 1 + max((_depth(v, limit - 1) for v in items), default=0)


def read_toml(text: str, where: str) -> dict[str, Any]:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(where, f"not valid TOML ({err})") from None
    except RecursionError:
        raise ScenarioError(where, f"nested deeper than {MAX_DEPTH} levels") from None
    if _depth(data) > MAX_DEPTH:
        raise ScenarioError(where, f"nested deeper than {MAX_DEPTH} levels")
    return data


def read_text_file(path: Path, where: str) -> str:
    """A file's text, read as UTF-8; ScenarioError naming `where` if it cannot be."""
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise ScenarioError(where, f"is not UTF-8 text (byte {err.start})") from None
    except OSError as err:
        raise ScenarioError(where, f"cannot be read ({err.strerror or err})") from None


def raw_scenario(name_or_path: str | Path) -> dict[str, Any]:
    """The scenario's TOML as a dict, from a built-in name or a file path."""
    text = str(name_or_path)
    if text in builtin_names():
        res = resources.files("ppcrl").joinpath("scenarios", f"{text}.toml")
        return read_toml(res.read_text(encoding="utf-8"), text)
    path = Path(text)
    if not path.is_file():
        known = ", ".join(builtin_names())
        raise ScenarioError("scenario", f"'{text}' is neither a built-in ({known}) nor a file")
    return read_toml(read_text_file(path, str(path)), str(path))


def parse_value(text: str) -> Any:
    """An override value: a TOML literal (number, bool, array, quoted string) or a bare word."""
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:
        raise ScenarioError("--set", f"value nested deeper than {MAX_DEPTH} levels") from None
    if _depth(value) > MAX_DEPTH:
        raise ScenarioError("--set", f"value nested deeper than {MAX_DEPTH} levels")
    return value


def _as_pairs(overrides: Overrides) -> list[tuple[str, Any]]:
    if overrides is None:
        return []
    if isinstance(overrides, Mapping):
        return list(overrides.items())
    pairs = []
    for item in overrides:
        if "=" not in item:
            raise ScenarioError("--set", f"'{item}' must look like dotted.path=VALUE")
        key, _, value = item.partition("=")
        pairs.append((key.strip(), parse_value(value.strip())))
    return pairs


def _plain_copy(obj: Any) -> Any:
    """A deep copy of TOML-like data, tuples as lists (as a TOML round trip gives them)."""
    if isinstance(obj, dict):
        return {k: _plain_copy(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain_copy(v) for v in obj]
    return obj


def apply_overrides(raw: dict[str, Any], overrides: Overrides) -> dict[str, Any]:
    """Set each dotted path (list items by index, e.g. followers.uavs.0.offset) in a copy."""
    out = _plain_copy(raw)
    for key, given in _as_pairs(overrides):
        value = _plain_copy(given)  # later overrides edit the copy, never the caller's data
        parts = key.split(".")
        if not all(parts):
            raise ScenarioError(key, "override path has an empty part")
        node: Any = out
        for depth, part in enumerate(parts[:-1]):
            here = ".".join(parts[: depth + 1])
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise ScenarioError(here, f"no list item {part} (length {len(node)})")
                node = node[int(part)]
            elif isinstance(node, dict):
                node = node.setdefault(part, {})
            else:
                raise ScenarioError(here, "is not a table, cannot set a field inside it")
        last = parts[-1]
        if isinstance(node, list):
            if not last.isdigit() or int(last) >= len(node):
                raise ScenarioError(key, f"no list item {last} (length {len(node)})")
            node[int(last)] = value
        elif isinstance(node, dict):
            node[last] = value
        else:
            parent = ".".join(parts[:-1])
            raise ScenarioError(parent, "is not a table, cannot set a field inside it")
    return out


def format_validation_error(
    err: ValidationError, top: str = "scenario", schema: str = "the schema"
) -> ScenarioError:
    """The first pydantic error as 'dotted.field: rule' (one line); `top` for the root."""
    errors = err.errors()
    # an unknown key first: a typo ([[follower.uavs]]) explains the errors it causes
    unknown = [e for e in errors if e["type"] == "extra_forbidden"]
    errors = unknown or errors
    field = _field(errors[0]["loc"])
    # a union reports one error per member: the deepest one is about the value given
    same = [e for e in errors if _field(e["loc"])[: len(field)] == field]
    first = max(same, key=lambda e: len(e["loc"]))
    loc = ".".join(_field(first["loc"])) or top
    msg = first["msg"].removeprefix("Value error, ")
    if first["type"] == "extra_forbidden":
        msg = f"unknown key (not part of {schema})"
    elif first["type"] == "missing":
        msg = "is required"
    named = _NAMED.match(msg) if loc == top else None
    if named:  # a cross-section check names its own field: 'communication.edges: …'
        return ScenarioError(named.group(1), named.group(2))
    return ScenarioError(loc, msg)


_NAMED = re.compile(r"^([a-z_]+(?:\.[a-z0-9_]+)+): (.+)$")


_TYPE_TAG = re.compile(r"^[a-z][a-z0-9_-]*(\[.*\])?$")


def _is_type_tag(part: object) -> bool:
    """A union member's tag pydantic puts in an error's location ('constrained-float')."""
    text = str(part)
    return (
        isinstance(part, str)
        and _TYPE_TAG.match(text) is not None
        and ("-" in text or "[" in text or text in {"float", "int", "str", "bool", "list"})
    )


def _field(loc: tuple[Any, ...]) -> tuple[str, ...]:
    return tuple(str(p) for p in loc if not _is_type_tag(p))


def validate(raw: Mapping[str, Any]) -> Scenario:
    """Validate a raw dict into a Scenario, raising ScenarioError with one line."""
    try:
        return Scenario.model_validate(dict(raw))
    except ValidationError as err:
        raise format_validation_error(err) from None


def unset_path(raw: dict[str, Any], path: str, where: str) -> None:
    """Delete a dotted path ('*' matches every item of a list) from raw, in place."""
    parts = path.split(".")
    if not all(parts):
        raise ScenarioError(where, f"'{path}' has an empty part")

    def walk(node: Any, depth: int) -> int:
        part = parts[depth]
        last = depth == len(parts) - 1
        if isinstance(node, list):
            if part == "*":
                idxs = range(len(node))
            elif part.isdigit() and int(part) < len(node):
                idxs = range(int(part), int(part) + 1)
            else:
                return 0
            if last:
                raise ScenarioError(where, f"'{path}' names a list item; unset a field")
            return sum(walk(node[i], depth + 1) for i in idxs)
        if not isinstance(node, dict) or part not in node:
            return 0
        if last:
            del node[part]
            return 1
        return walk(node[part], depth + 1)

    if walk(raw, 0) == 0:
        raise ScenarioError(where, f"'{path}' is not in the scenario")


def load_scenario(
    name_or_path: str | Path, overrides: Overrides = None, unset: Sequence[str] = ()
) -> Scenario:
    """Load a built-in scenario by name or a TOML file, apply dotted overrides, validate.

    Parameters
    ----------
    name_or_path : str or Path
        A built-in name (`builtin_names()`) or a TOML file.
    overrides : mapping or sequence of "dotted.path=VALUE", optional
        Values to set, e.g. ``{"sim.duration": 10.0}`` or ``["sim.seed=3"]``; list items
        by index (``followers.uavs.0.offset``).
    unset : sequence of str
        Dotted paths deleted first ('*' for every list item), e.g.
        'followers.uavs.*.initial_error' so that the initial errors are drawn from the seed.

    Returns
    -------
    Scenario
        Validated and immutable; also resolved once (initial errors checked inside the
        funnel, `ppcrl.engine.setup.resolve`).

    Raises
    ------
    ScenarioError
        A ValueError whose text is one line 'field: rule'.
    """
    from ppcrl.engine.setup import resolve  # local: setup imports this module's types

    raw = _plain_copy(raw_scenario(name_or_path))
    for path in unset:
        unset_path(raw, path, "--unset")
    scenario = validate(apply_overrides(raw, overrides))
    resolve(scenario)
    return scenario


def _drop_none(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _drop_none(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, list):
        return [_drop_none(v) for v in obj]
    return obj


def scenario_toml(scenario: Scenario) -> str:
    """A scenario as TOML, every default written out.

    Parameters
    ----------
    scenario : Scenario
        A validated scenario.

    Returns
    -------
    str
        TOML text that `load_scenario` reads back to the same scenario.
    """
    return tomli_w.dumps(_drop_none(scenario.model_dump(mode="python")))
