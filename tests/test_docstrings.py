"""Every public name of `ppcrl` documents itself in numpydoc form (Parameters, Returns)."""

import inspect

import ppcrl


def _members(obj):
    """(qualified name, object, is_property) of a public name and its public methods."""
    yield obj.__name__, obj, False
    if inspect.isclass(obj):
        for name, value in vars(obj).items():
            if name.startswith("_") or name.startswith("model_"):  # pydantic's own
                continue
            if isinstance(value, property):
                yield f"{obj.__name__}.{name}", value.fget, True
            elif callable(getattr(value, "__func__", value)):
                yield f"{obj.__name__}.{name}", getattr(value, "__func__", value), False


def _missing(qual, f, is_property):
    doc = inspect.getdoc(f) or ""
    if not doc:
        return [f"{qual}: no docstring"]
    if is_property:
        return []
    out = []
    target = f.__init__ if inspect.isclass(f) and "__init__" in vars(f) else f
    try:
        params = [p for p in inspect.signature(target).parameters if p not in ("self", "cls")]
    except (TypeError, ValueError):
        params = []
    if inspect.isclass(f) and params == ["args", "kwargs"]:
        params = []
    if params and "Parameters\n----------" not in doc:
        out.append(f"{qual}: no Parameters section")
    if not inspect.isclass(f):
        ret = inspect.signature(f).return_annotation
        if ret not in (None, "None") and "Returns\n-------" not in doc:
            out.append(f"{qual}: no Returns section")
    return out


def test_every_public_name_has_parameters_and_returns():
    missing = [
        line
        for name in ppcrl.__all__
        for qual, f, is_property in _members(getattr(ppcrl, name))
        for line in _missing(qual, f, is_property)
    ]
    assert not missing, "\n".join(missing)


def test_the_check_finds_a_missing_section():
    def bare(x: int) -> int:
        """Doubles x."""
        return 2 * x

    assert _missing("bare", bare, False) == [
        "bare: no Parameters section",
        "bare: no Returns section",
    ]
