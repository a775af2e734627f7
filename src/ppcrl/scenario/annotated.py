"""A scenario as TOML with each field's description (unit, frame, rule) as a comment.

`ppcrl scenario show --annotated` prints it; the values are the resolved scenario's, every
default written out, so the file loads back to the same scenario.
"""

from typing import Any

import tomli_w
from pydantic import BaseModel

from ppcrl.scenario.schema import Scenario


def _comment(model: type[BaseModel], name: str) -> list[str]:
    info = model.model_fields[name]
    rules = [
        f"{op} {getattr(m, attr):g}"
        for m in info.metadata
        for op, attr in (("≥", "ge"), (">", "gt"), ("≤", "le"), ("<", "lt"))
        if isinstance(getattr(m, attr, None), int | float)
    ]
    line = "; ".join(x for x in (info.description or "", ", ".join(rules)) if x)
    return [f"# {line}"] if line else []


def _value_line(name: str, value: Any) -> str:
    return tomli_w.dumps({name: value}).strip()


def _table(model: BaseModel, header: str, out: list[str]) -> None:
    cls = type(model)
    scalars, tables, arrays = [], [], []
    for name in cls.model_fields:
        value = getattr(model, name)
        if isinstance(value, BaseModel):
            tables.append((name, value))
        elif isinstance(value, list) and value and isinstance(value[0], BaseModel):
            arrays.append((name, value))
        elif value is not None:
            scalars.append((name, value))
    if header and scalars:
        out += ["", f"[{header}]"]
    for name, value in scalars:
        dumped = value.model_dump(mode="python") if isinstance(value, BaseModel) else value
        out += [*_comment(cls, name), _value_line(name, dumped)]
    for name, sub in tables:
        _table(sub, f"{header}.{name}" if header else name, out)
    for name, items in arrays:
        full = f"{header}.{name}" if header else name
        for item in items:
            out += ["", f"[[{full}]]"]
            inner: list[str] = []
            _table(item, "", inner)
            out += [line for line in inner if line]


def annotated_toml(scenario: Scenario) -> str:
    """The scenario as commented TOML (loads back to the same scenario)."""
    out: list[str] = [f"# ppcrl scenario '{scenario.name}': every field, with its unit and rule"]
    _table(scenario, "", out)
    return "\n".join(out).lstrip("\n") + "\n"
