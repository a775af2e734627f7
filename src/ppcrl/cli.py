"""The `ppcrl` command line: thin typer commands that delegate to the library.

Domain errors are mapped to exit codes here and nowhere else: ScenarioError (bad input)
→ 2 with one line on stderr, a diverged run → 3.
"""

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from ppcrl.core.kinds import KIND_HELP
from ppcrl.errors import ScenarioError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Safe learning-based formation control of fixed-wing UAV swarms.",
)
scenario_app = typer.Typer(no_args_is_help=True, help="List and show scenarios.")
app.add_typer(scenario_app, name="scenario")

EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3

console = Console()
err_console = Console(stderr=True, highlight=False, soft_wrap=True)


def fail(err: ScenarioError) -> typer.Exit:
    """Print one line 'error: field: rule' on stderr and return the exit for bad input."""
    err_console.print(f"error: {err}", markup=False)
    return typer.Exit(EXIT_BAD_INPUT)


@app.command()
def run(
    scenario: Annotated[str, typer.Argument(help="built-in name or TOML file")] = "paper",
    out: Annotated[Path, typer.Option("--out", help="output directory")] = Path("runs/paper"),
    controller: Annotated[str | None, typer.Option("--controller", help=KIND_HELP)] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="dotted.path=VALUE")] = None,
    no_acmi: Annotated[bool, typer.Option("--no-acmi", help="skip flight.acmi")] = False,
    acmi_zip: Annotated[bool, typer.Option("--acmi-zip", help="write flight.zip.acmi")] = False,
    acmi_rate: Annotated[
        float, typer.Option("--acmi-rate", help="ACMI frames per second (≤ 1/dt)")
    ] = 20.0,
    no_figures: Annotated[bool, typer.Option("--no-figures", help="skip figures")] = False,
) -> None:
    """Simulate a scenario and write metrics, time series, figures and a Tacview file."""
    from ppcrl.output import RunOptions, run_to_dir

    opts = RunOptions(
        acmi=not no_acmi, acmi_zip=acmi_zip, acmi_rate_hz=acmi_rate, figures=not no_figures
    )
    try:
        metrics = run_to_dir(
            scenario,
            out,
            controller=controller,
            overrides=set_ or [],
            options=opts,
            console=console,
        )
    except ScenarioError as err:
        raise fail(err) from None
    if metrics["diverged"]:
        err_console.print(
            f"error: run diverged (non-finite state) at t = "
            f"{metrics['diverged_time_s']:.2f} s; metrics written to {out}"
        )
        raise typer.Exit(EXIT_DIVERGED)


@app.command()
def validate(file: Annotated[str, typer.Argument(help="scenario TOML file or name")]) -> None:
    """Validate a scenario; print 'ok' or one line naming the field and the rule."""
    from ppcrl.scenario import load_scenario

    try:
        sc = load_scenario(file)
    except ScenarioError as err:
        raise fail(err) from None
    console.print(f"ok: {sc.name} ({sc.followers.count()} followers)")


@scenario_app.command("list")
def scenario_list() -> None:
    """List the built-in scenarios."""
    from ppcrl.scenario import builtin_names
    from ppcrl.scenario.load import raw_scenario

    for name in builtin_names():
        console.print(f"{name:<16} {raw_scenario(name).get('description', '')}", markup=False)


@scenario_app.command("show")
def scenario_show(
    name: Annotated[str, typer.Argument(help="built-in name or TOML file")],
    set_: Annotated[list[str] | None, typer.Option("--set", help="dotted.path=VALUE")] = None,
) -> None:
    """Print the full resolved TOML of a scenario, every default written out."""
    from ppcrl.scenario import load_scenario, scenario_toml

    try:
        sc = load_scenario(name, set_ or [])
    except ScenarioError as err:
        raise fail(err) from None
    typer.echo(scenario_toml(sc), nl=False)


@app.command()
def bench(
    quick: Annotated[bool, typer.Option("--quick", help="reduced set, under 30 s")] = False,
    json_path: Annotated[Path | None, typer.Option("--json", help="write figures here")] = None,
) -> None:
    """Benchmark the engine against a naive loop and SciPy solve_ivp."""
    from ppcrl.bench import run_bench

    run_bench(quick=quick, json_path=json_path, console=console)


@app.command()
def reproduce(
    out: Annotated[Path, typer.Option("--out", help="output directory")] = Path("runs/reproduce"),
    quick: Annotated[bool, typer.Option("--quick", help="short horizon, few seeds")] = False,
) -> None:
    """Reproduce the paper's study: ablation, sensitivity, figures and a claims verdict."""
    from ppcrl.reproduce import run_reproduce

    try:
        run_reproduce(out=out, quick=quick, console=console)
    except ScenarioError as err:
        raise fail(err) from None


@app.command()
def campaign(
    spec: Annotated[str, typer.Argument(help="campaign TOML file or built-in name")],
    out: Annotated[Path, typer.Option("--out", help="output directory")],
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="address of a running Dask scheduler")
    ] = None,
    workers: Annotated[int | None, typer.Option("--workers", min=1, help="local workers")] = None,
    resume: Annotated[bool, typer.Option("--resume", help="keep finished chunks")] = False,
) -> None:
    """Run a Monte Carlo campaign on Dask, chunk by chunk, resumable."""
    from ppcrl.campaign import run_campaign

    try:
        run_campaign(
            spec, out, scheduler=scheduler, workers=workers, resume=resume, console=console
        )
    except ScenarioError as err:
        raise fail(err) from None


def main() -> None:
    """Console-script entry point."""
    app()
