"""A prepared campaign: the base scenario, the grid settings and each run's values.

Everything here is a pure function of the spec (and the base scenario file it names):
run j's grid setting is ``j % settings``, its simulation seed and its random draws come
from ``numpy.random.SeedSequence(spec.seed, spawn_key=(j, ·))``, so a run's result does not
depend on the chunk it lands in, the number of workers or what ran before it. The seed
does not depend on the controller either: every controller flies the same draws (common
random numbers), which makes the controller comparison paired.
"""

import contextlib
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ppcrl.campaign.spec import CampaignSpec, Vary
from ppcrl.errors import ScenarioError
from ppcrl.scenario.load import apply_overrides, builtin_names, raw_scenario, unset_path, validate

FORMAT = 1
UNKNOWN_KEY = "unknown key (not part of the schema)"


def _label_value(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list):
        return "[" + ", ".join(_label_value(v) for v in value) + "]"
    return str(value)


@dataclass
class Setting:
    index: int
    values: dict[str, Any]  # grid field → value
    label: str


@dataclass
class Plan:
    """What every worker needs to run any chunk (small, picklable)."""

    spec: CampaignSpec
    base: dict[str, Any]  # base scenario raw dict with unset and set applied
    settings: list[Setting]
    digest: str = ""
    baseline: dict[str, Any] = field(default_factory=dict)  # one-at-a-time: first values

    @property
    def total(self) -> int:
        return self.spec.runs * len(self.spec.controllers)

    def chunk_runs(self, chunk: int) -> range:
        cs = self.spec.chunk_size
        return range(chunk * cs, min((chunk + 1) * cs, self.spec.runs))

    def chunk_rows(self, chunk: int) -> int:
        return len(self.chunk_runs(chunk)) * len(self.spec.controllers)

    def run_values(self, j: int) -> tuple[int, int, dict[str, Any]]:
        """(setting index, simulation seed, {field: value}) of run j (0 ≤ j < runs)."""
        s = self.settings[j % len(self.settings)]
        seed = int(
            np.random.SeedSequence(self.spec.seed, spawn_key=(j, 0)).generate_state(1, np.uint64)[0]
            >> np.uint64(1)
        )
        values = dict(s.values)
        for n, v in enumerate(self.spec.vary):
            if not v.is_grid:
                rng = np.random.default_rng(
                    np.random.SeedSequence(self.spec.seed, spawn_key=(j, 1 + n))
                )
                values[v.field] = draw(v, rng)
        return s.index, seed, {v.field: values[v.field] for v in self.spec.vary}

    def scenario_raw(self, j: int) -> tuple[int, int, dict[str, Any], dict[str, Any]]:
        """(setting, seed, values, the run's raw scenario dict) of run j."""
        setting, seed, values = self.run_values(j)
        raw = apply_overrides(self.base, {"sim.seed": seed, **self.edits(values)})
        return setting, seed, values, raw

    def edits(self, values: dict[str, Any]) -> dict[str, Any]:
        """The scenario edits of a run's values: a case axis gives its case's edits."""
        out: dict[str, Any] = {}
        for v in self.spec.vary:
            if v.cases is not None:
                out.update(v.cases[values[v.field]])
            elif v.field in values:
                out[v.field] = values[v.field]
        return out


def _given(x: float | None) -> float:
    """A distribution parameter the spec's validation guarantees is there."""
    if x is None:
        raise ValueError("a distribution parameter is missing (the spec was not validated)")
    return x


def draw(v: Vary, rng: np.random.Generator) -> Any:
    """One seeded draw of a random field."""
    d = v.distribution
    if d == "uniform":
        return float(rng.uniform(_given(v.low), _given(v.high)))
    if d == "loguniform":
        return float(math.exp(rng.uniform(math.log(_given(v.low)), math.log(_given(v.high)))))
    if d == "normal":
        return float(rng.normal(_given(v.mean), _given(v.sigma)))
    if d == "integers":
        return int(rng.integers(int(_given(v.low)), int(_given(v.high)), endpoint=True))
    choices = v.choices or []
    return choices[int(rng.integers(0, len(choices)))]


def make_settings(spec: CampaignSpec) -> tuple[list[Setting], dict[str, Any]]:
    grid = spec.grid()
    if not grid:
        return [Setting(0, {}, "all")], {}
    baseline = {v.field: v.values[0] for v in grid if v.values}
    combos: list[dict[str, Any]] = []
    labels: list[str] = []
    if spec.design == "product":
        for vals in itertools.product(*(v.values or [] for v in grid)):
            combos.append({v.field: x for v, x in zip(grid, vals, strict=True)})
            labels.append(
                ", ".join(f"{v.name}={_label_value(x)}" for v, x in zip(grid, vals, strict=True))
            )
    else:
        combos.append(dict(baseline))
        labels.append("baseline")
        for v in grid:
            for x in (v.values or [])[1:]:
                combos.append({**baseline, v.field: x})
                labels.append(f"{v.name}={_label_value(x)}")
    return [Setting(i, c, lab) for i, (c, lab) in enumerate(zip(combos, labels, strict=True))], (
        baseline if spec.design == "one-at-a-time" else {}
    )


def _representative(v: Vary) -> Any:
    if v.values is not None:
        return v.values[0]
    if v.distribution == "normal":
        return v.mean
    if v.distribution == "choice":
        return v.choices[0] if v.choices else None
    if v.distribution == "integers":
        return int(_given(v.low))
    return v.low


def _check_scenario(raw: dict[str, Any]) -> None:
    """Validate and resolve raw; a funnel infeasible from the base seed's draw is not an
    error of the spec (each run's own draw is checked, and rejected, when it runs)."""
    from ppcrl.engine.setup import resolve  # local: keep campaign import light
    from ppcrl.errors import InfeasibleFunnel

    with contextlib.suppress(InfeasibleFunnel):
        resolve(validate(raw))


def prepare(spec: CampaignSpec, spec_dir: Path | None) -> Plan:
    """Load and edit the base scenario and check every field path and grid value."""
    scen = spec.scenario
    if spec_dir is not None and scen not in builtin_names() and not Path(scen).is_absolute():
        candidate = spec_dir / scen
        if candidate.is_file():
            scen = str(candidate)
    base = raw_scenario(scen)
    validate(base)  # the base file itself must be valid (its own errors, unchanged)
    for n, path in enumerate(spec.unset):
        unset_path(base, path, f"unset.{n}")
    try:
        base = apply_overrides(base, spec.set_)
        _check_scenario(base)
    except ScenarioError as err:
        where = "set" if err.field == "scenario" else f"set.{err.field}"
        raise ScenarioError(where, err.rule) from None
    for n, v in enumerate(spec.vary):
        if v.cases is not None:
            for name, edits in v.cases.items():
                try:
                    _check_scenario(apply_overrides(base, edits))
                except ScenarioError as err:
                    raise ScenarioError(f"vary.{n}.cases.{name}", str(err)) from None
            continue
        try:
            trial = apply_overrides(base, {v.field: _representative(v)})
        except ScenarioError as err:
            raise ScenarioError(f"vary.{n}.field", f"'{v.field}': {err}") from None
        try:
            validate(trial)
        except ScenarioError as err:
            if err.rule == UNKNOWN_KEY:  # other rules: a grid value is checked below,
                where = "" if err.field == v.field else f" ({err.field} is unknown)"
                raise ScenarioError(  # a random draw that breaks one marks that run failed
                    f"vary.{n}.field", f"'{v.field}' is not a scenario field{where}"
                ) from None
        if v.values is not None:
            for k, x in enumerate(v.values):
                try:
                    _check_scenario(apply_overrides(base, {v.field: x}))
                except ScenarioError as err:
                    raise ScenarioError(f"vary.{n}.values.{k}", str(err)) from None
    settings, baseline = make_settings(spec)
    digest = hashlib.sha256(
        json.dumps(
            {"format": FORMAT, "spec": spec.model_dump(mode="json", by_alias=True), "base": base},
            sort_keys=True,
            default=str,
        ).encode()
    ).hexdigest()
    return Plan(spec=spec, base=base, settings=settings, digest=digest, baseline=baseline)
