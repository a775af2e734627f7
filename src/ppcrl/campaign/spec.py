"""The campaign spec: a TOML file validated by pydantic (unknown keys rejected everywhere).

A spec names a base scenario, base edits (``unset`` then ``set``), the fields to vary and
how many runs each controller gets::

    name = "noise"
    scenario = "paper"                 # built-in name, or a path relative to the spec file
    controllers = ["ppc-rl", "no-ppc"]
    runs = 200                         # per controller
    seed = 1                           # every run's seed derives from (seed, run index)
    chunk_size = 25                    # runs per chunk (× controllers simulations)
    design = "product"                 # or "one-at-a-time"
    unset = ["followers.uavs.*.initial_error"]

    [set]                              # dotted scenario paths, applied to the base
    "followers.initial_error_fraction" = 0.9

    [[vary]]                           # a grid: the settings cycle over its values
    field = "sensors.noise_sigma_m"
    values = [0.0, 0.05, 0.1]

    [[vary]]                           # a seeded random draw per run
    field = "link.delay_s"
    distribution = "uniform"
    low = 0.0
    high = 0.1

    [[vary]]                           # named cases, each a set of edits; field names the column
    field = "case.information"
    cases = { leader = {}, neighbours = { "communication.information" = "neighbours" } }

Errors are one line, 'field: rule', like the scenario loader's.
"""

import math
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ppcrl.core.kinds import ControllerKind
from ppcrl.errors import ScenarioError
from ppcrl.scenario.load import format_validation_error, read_text_file, read_toml
from ppcrl.scenario.schema import Text

Distribution = Literal["uniform", "loguniform", "normal", "integers", "choice"]
Design = Literal["product", "one-at-a-time"]
#: a value for a scenario field: checked by the scenario schema (which names the field)
Scalar = bool | int | Annotated[float, Field(allow_inf_nan=True)] | str
Value = Scalar | list[Scalar] | list[list[Scalar]]

#: the parameters each distribution takes (all others must be left out)
PARAMS: dict[str, tuple[str, ...]] = {
    "uniform": ("low", "high"),
    "loguniform": ("low", "high"),
    "normal": ("mean", "sigma"),
    "integers": ("low", "high"),
    "choice": ("choices",),
}
MAX_SETTINGS = 100_000


class Strict(BaseModel):
    # strict types and finite numbers, as in the scenario schema
    model_config = ConfigDict(
        extra="forbid", populate_by_name=True, strict=True, allow_inf_nan=False
    )


class Vary(Strict):
    """One varied field: a grid (``values``) or a seeded random draw (``distribution``)."""

    field: Text = Field(min_length=1, description="dotted scenario path, e.g. link.delay_s")
    label: Text | None = Field(None, description="short name for tables and figures")
    values: list[Value] | None = Field(None, min_length=1, description="grid values")
    distribution: Distribution | None = None
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    sigma: float | None = Field(None, ge=0)
    choices: list[Value] | None = Field(None, min_length=1)
    cases: dict[Text, dict[str, Any]] | None = Field(
        None,
        min_length=1,
        description="named sets of edits ('case' = {dotted.path = value, …}): a grid over "
        "the case names; `field` then only names the column",
    )

    @model_validator(mode="after")
    def _one_kind(self) -> "Vary":
        parts = self.field.split(".")
        if not all(parts) or len(parts) < 2:
            raise ValueError(f"field '{self.field}' must be a dotted path like sim.duration")
        if self.cases is not None:
            if self.values is not None or self.distribution is not None:
                raise ValueError("give cases alone, without values or a distribution")
            self.values = list(self.cases)
            return self
        given = {
            k for k in ("low", "high", "mean", "sigma", "choices") if getattr(self, k) is not None
        }
        if (self.values is None) == (self.distribution is None):
            raise ValueError("give exactly one of values (a grid) or distribution (a draw)")
        if self.values is not None:
            if given:
                raise ValueError(f"{sorted(given)[0]} only goes with a distribution")
            return self
        dist = self.distribution or "uniform"
        allowed = set(PARAMS[dist])
        extra = sorted(given - allowed)
        if extra:
            raise ValueError(f"{extra[0]} is not a parameter of the {dist} distribution")
        missing = [k for k in PARAMS[dist] if k not in given]
        if missing:
            raise ValueError(f"the {dist} distribution needs {missing[0]}")
        if dist in ("uniform", "loguniform", "integers"):
            lo, hi = float(self.low or 0.0), float(self.high or 0.0)  # given: checked above
            if not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi:
                raise ValueError("low must be below high (both finite)")
            if dist == "loguniform" and lo <= 0:
                raise ValueError("loguniform needs low > 0")
            if dist == "integers" and (lo != int(lo) or hi != int(hi)):
                raise ValueError("integers needs whole numbers low and high")
        mean, sigma = self.mean or 0.0, self.sigma or 0.0
        if dist == "normal" and not (math.isfinite(mean) and math.isfinite(sigma)):
            raise ValueError("mean and sigma must be finite")
        return self

    @property
    def is_grid(self) -> bool:
        return self.values is not None

    @property
    def name(self) -> str:
        return self.label or self.field


class CampaignSpec(Strict):
    name: Text = Field(min_length=1)
    description: Text = ""
    scenario: Text = Field(min_length=1, description="base scenario: built-in name or file")
    controllers: list[ControllerKind] = Field(min_length=1)
    runs: int = Field(ge=1, le=10_000_000, description="runs per controller")
    seed: int = Field(0, ge=0, lt=2**63)
    chunk_size: int = Field(32, ge=1, le=100_000, description="runs per chunk")
    design: Design = "product"
    unset: list[Text] = Field(default_factory=list, description="dotted paths to delete")
    set_: dict[str, Any] = Field(
        default_factory=dict, alias="set", description="dotted path = value, applied to the base"
    )
    vary: list[Vary] = Field(default_factory=list)

    @model_validator(mode="after")
    def _checks(self) -> "CampaignSpec":
        if len(set(self.controllers)) != len(self.controllers):
            raise ValueError("controllers must not repeat")
        fields = [v.field for v in self.vary]
        for f in fields:
            if fields.count(f) > 1:
                raise ValueError(f"vary lists field '{f}' twice")
        for f in fields:
            if f == "sim.seed":
                raise ValueError("sim.seed is derived per run from seed; vary seed instead")
        n = self.settings_count()
        if n > MAX_SETTINGS:
            raise ValueError(f"the grid has {n} settings, more than {MAX_SETTINGS}")
        if self.runs < n:
            raise ValueError(
                f"runs ({self.runs}) must be at least the number of grid settings ({n})"
            )
        return self

    def grid(self) -> list[Vary]:
        return [v for v in self.vary if v.is_grid]

    def settings_count(self) -> int:
        sizes = [len(v.values or []) for v in self.grid()]
        if not sizes:
            return 1
        if self.design == "product":
            return math.prod(sizes)
        return 1 + sum(s - 1 for s in sizes)

    @property
    def chunks(self) -> int:
        return -(-self.runs // self.chunk_size)


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """{'sim': {'duration': 10}} and {'sim.duration': 10} both → {'sim.duration': 10}."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, f"{path}."))
        else:
            out[path] = value
    return out


def builtin_campaigns() -> list[str]:
    """Names of the campaigns shipped with the package."""
    files = resources.files("ppcrl").joinpath("campaigns")
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))


def read_spec_text(name_or_path: str | Path) -> tuple[str, str, Path | None]:
    """(TOML text, where, directory of the file or None for a built-in)."""
    text = str(name_or_path)
    if text in builtin_campaigns():
        res = resources.files("ppcrl").joinpath("campaigns", f"{text}.toml")
        return res.read_text(encoding="utf-8"), text, None
    path = Path(text)
    if not path.is_file():
        known = ", ".join(builtin_campaigns())
        raise ScenarioError("campaign", f"'{text}' is neither a built-in ({known}) nor a file")
    return read_text_file(path, str(path)), str(path), path.resolve().parent


def parse_spec(text: str, where: str = "campaign") -> CampaignSpec:
    """Validate campaign TOML text into a CampaignSpec (ScenarioError, one line)."""
    raw = read_toml(text, where)
    if isinstance(raw.get("set"), dict):
        raw["set"] = _flatten(raw["set"])
    try:
        return CampaignSpec.model_validate(raw)
    except ValidationError as err:
        raise format_error(err) from None


def format_error(err: ValidationError) -> ScenarioError:
    """The first pydantic error as 'dotted.field: rule' (one line); 'campaign' at the top."""
    return format_validation_error(err, top="campaign", schema="the campaign spec")
