"""The `ppcrl` command line: thin typer commands that delegate to the library.

Domain errors are mapped to exit codes here and nowhere else: ScenarioError (bad input,
options included) → 2 with one line on stderr, a diverged run → 3, `run --strict` on a
run that left its funnel or came too close → 4, a campaign that did not finish every
chunk → 5. No user text is ever read as rich markup.
"""

import gc
import signal
import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from typer.core import TyperGroup

from ppcrl.core.kinds import KIND_HELP
from ppcrl.errors import CampaignIncomplete, ScenarioError, printable

EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3
EXIT_STRICT = 4
EXIT_INCOMPLETE = 5


#: what typer raises for a bad command line (typer ≥ 0.28 has its own, without click)
USAGE_ERRORS: tuple[type[Exception], ...] = (typer.TyperException,)
ABORTS: tuple[type[BaseException], ...] = (typer.Abort,)


class OneLineErrors(TyperGroup):
    """Usage errors (a bad option value, an unknown option) as one line and exit 2."""

    def main(self, *args: Any, **kwargs: Any) -> Any:
        kwargs["standalone_mode"] = False
        try:
            rv = super().main(*args, **kwargs)
        except USAGE_ERRORS as err:
            fmt = getattr(err, "format_message", None)
            message = fmt() if callable(fmt) else str(err)
            if type(err).__name__ == "NoArgsIsHelpError":  # `ppcrl` alone: the help
                print(message)
            else:
                err_console.print(f"error: {printable(message)}", markup=False)
            sys.exit(EXIT_BAD_INPUT)
        except ABORTS:
            sys.exit(130)
        if isinstance(rv, int):  # typer.Exit(code) in non-standalone mode
            sys.exit(rv)
        return rv


app = typer.Typer(
    cls=OneLineErrors,
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
    help="Safe learning-based formation control of fixed-wing UAV swarms.",
)
scenario_app = typer.Typer(no_args_is_help=True, help="List and show scenarios.")
app.add_typer(scenario_app, name="scenario")

#: options several commands share, declared once
ControllerOption = Annotated[str | None, typer.Option("--controller", help=KIND_HELP)]
SetOption = Annotated[list[str] | None, typer.Option("--set", help="dotted.path=VALUE")]
UnsetOption = Annotated[
    list[str] | None,
    typer.Option("--unset", help="dotted.path to delete first ('*': every list item)"),
]

console = Console(highlight=False)
err_console = Console(stderr=True, highlight=False, soft_wrap=True)


def _version(value: bool) -> None:
    if value:
        from ppcrl import __version__

        print(f"ppcrl {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="print the version and exit"
        ),
    ] = False,
) -> None:
    """Safe learning-based formation control of fixed-wing UAV swarms."""


def warn(lines: list[str]) -> None:
    """Each suspicious-but-legal finding as one line 'warning: field: text' on stderr."""
    for line in lines:
        err_console.print(f"warning: {printable(line)}", markup=False)


def fail(err: ScenarioError) -> typer.Exit:
    """Print one line 'error: field: rule' on stderr and return the exit for bad input."""
    err_console.print(f"error: {printable(str(err))}", markup=False)
    return typer.Exit(EXIT_BAD_INPUT)


@app.command()
def run(
    scenario: Annotated[str, typer.Argument(help="built-in name or TOML file")] = "paper",
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="run folder: new, empty or a previous ppcrl run "
            "(default: a fresh runs/<scenario>-<controller>-<n>)",
        ),
    ] = None,
    controller: ControllerOption = None,
    set_: SetOption = None,
    unset: UnsetOption = None,
    strict: Annotated[
        bool,
        typer.Option(
            "--strict",
            help="exit 4 when the funnel was left or two UAVs came closer than "
            "safety.min_separation_m",
        ),
    ] = False,
    no_acmi: Annotated[bool, typer.Option("--no-acmi", help="skip flight.acmi")] = False,
    acmi_zip: Annotated[bool, typer.Option("--acmi-zip", help="write flight.zip.acmi")] = False,
    acmi_rate: Annotated[
        float, typer.Option("--acmi-rate", help="ACMI frames per second (≤ 1/dt)")
    ] = 20.0,
    no_figures: Annotated[bool, typer.Option("--no-figures", help="skip figures")] = False,
) -> None:
    """Simulate a scenario and write metrics, time series, figures and a Tacview file."""
    from ppcrl import drawer

    # forked before the engine is imported: it imports matplotlib meanwhile (ppcrl.drawer)
    drawing = None if no_figures else drawer.start()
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
            unset=unset or [],
            on_warning=warn,
            drawer=drawing,
        )
    except ScenarioError as err:
        raise fail(err) from None
    if metrics["diverged"]:
        err_console.print(
            f"error: run diverged (non-finite state) at t = "
            f"{metrics['diverged_time_s']:.2f} s; outputs up to then written to "
            f"{printable(metrics['out'])}",
            markup=False,
        )
        raise typer.Exit(EXIT_DIVERGED)
    if strict and not metrics["held"]:
        raise typer.Exit(EXIT_STRICT)


@app.command()
def validate(
    file: Annotated[str, typer.Argument(help="scenario TOML file or name")],
    controller: ControllerOption = None,
    set_: SetOption = None,
    unset: UnsetOption = None,
) -> None:
    """Validate a scenario; print 'ok' or one line naming the field and the rule.

    It runs every check `ppcrl run` makes before it starts (the memory pre-flight
    included), so it says ok exactly when `run` would start."""
    from ppcrl.engine.preflight import size
    from ppcrl.output import prepare

    try:
        sc, est = prepare(file, controller, set_ or [], unset=unset or [])
    except ScenarioError as err:
        raise fail(err) from None
    from ppcrl.scenario.suspicious import suspicious

    warn(suspicious(sc))
    console.print(
        f"ok: {sc.name} ({sc.followers.count()} followers, {est.steps} steps, about "
        f"{size(est.bytes)})",
        markup=False,
    )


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
    set_: SetOption = None,
    annotated: Annotated[
        bool, typer.Option("--annotated", help="each field's unit and rule as a comment")
    ] = False,
    unset: UnsetOption = None,
) -> None:
    """Print the full resolved TOML of a scenario, every default written out."""
    from ppcrl.scenario import load_scenario, scenario_toml
    from ppcrl.scenario.annotated import annotated_toml

    try:
        sc = load_scenario(name, set_ or [], unset or [])
    except ScenarioError as err:
        raise fail(err) from None
    typer.echo(annotated_toml(sc) if annotated else scenario_toml(sc), nl=False)


@scenario_app.command("schema")
def scenario_schema() -> None:
    """Print the scenario schema as JSON Schema (for editors that validate TOML with it)."""
    import json

    from ppcrl.scenario.schema import Scenario

    typer.echo(json.dumps(Scenario.model_json_schema(), indent=2, ensure_ascii=False))


@app.command("compare")
def compare_cmd(
    scenario: Annotated[str, typer.Argument(help="built-in name or TOML file")] = "paper",
    controllers: Annotated[
        str, typer.Option("--controllers", help="comma-separated, e.g. ppc-rl,no-rl,no-ppc")
    ] = "ppc-rl,no-rl,no-ppc",
    out: Annotated[
        Path | None,
        typer.Option("--out", help="folder (default: a fresh runs/<scenario>-compare-<n>)"),
    ] = None,
    set_: SetOption = None,
) -> None:
    """Fly one scenario with several controllers on the same draws: a table and overlays."""
    from rich.table import Table

    from ppcrl.compare import COLUMNS, compare, parse_controllers, table_rows

    try:
        results, where = compare(scenario, parse_controllers(controllers), out, set_ or [])
    except ScenarioError as err:
        raise fail(err) from None
    table = Table()
    for title in ("controller", *(t for _, t in COLUMNS)):
        table.add_column(title, justify="right")
    for row in table_rows(results):
        table.add_row(*row)
    console.print(table)
    console.print(f"wrote {printable(str(where))}", markup=False)


@app.command()
def plot(
    run_dir: Annotated[Path, typer.Argument(help="a run folder written by ppcrl run")],
) -> None:
    """Redraw a run folder's figures and 3-D views from its time series."""
    from ppcrl.output import redraw

    try:
        written = redraw(run_dir)
    except ScenarioError as err:
        raise fail(err) from None
    console.print(f"wrote {len(written)} figures in {printable(str(run_dir))}", markup=False)


@app.command()
def bench(
    quick: Annotated[bool, typer.Option("--quick", help="reduced set, under 30 s")] = False,
    json_path: Annotated[
        Path | None,
        typer.Option(
            "--json",
            help="also write every figure as JSON to this file (new, or a previous bench JSON)",
        ),
    ] = None,
) -> None:
    """Benchmark the engine against a naive loop and SciPy solve_ivp."""
    from ppcrl.bench import run_bench

    try:
        run_bench(quick=quick, json_path=json_path, console=console)
    except ScenarioError as err:
        raise fail(err) from None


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
    tls_ca: Annotated[
        Path | None, typer.Option("--tls-ca", help="CA file: talk TLS to --scheduler")
    ] = None,
    tls_cert: Annotated[Path | None, typer.Option("--tls-cert", help="client certificate")] = None,
    tls_key: Annotated[Path | None, typer.Option("--tls-key", help="client key")] = None,
) -> None:
    """Run a Monte Carlo campaign on Dask, chunk by chunk, resumable.

    Exits 5 when some chunk did not finish (the summary says "incomplete"); --resume
    then runs only those."""
    from ppcrl.campaign import run_campaign
    from ppcrl.campaign.runner import Tls

    tls = None if tls_ca is None and tls_cert is None else Tls(tls_ca, tls_cert, tls_key)
    try:
        run_campaign(
            spec,
            out,
            scheduler=scheduler,
            workers=workers,
            resume=resume,
            console=console,
            tls=tls,
        )
    except ScenarioError as err:
        raise fail(err) from None
    except CampaignIncomplete as err:
        err_console.print(f"error: campaign {err}; rerun with --resume", markup=False)
        raise typer.Exit(EXIT_INCOMPLETE) from None


# the hardware-in-the-loop commands (their module uses the shared options above; mypy
# cannot type a name through the import cycle)
from ppcrl.hil import cli as _hil_cli  # noqa: E402

app.add_typer(_hil_cli.hil_app, name="hil")  # type: ignore[has-type]
from ppcrl.optimal import cli as _optimal_cli  # noqa: E402

app.command("optimal")(_optimal_cli.optimal_cmd)


def _terminate(signum: int, frame: object) -> None:
    """SIGTERM as SystemExit, so a run's clean-up (its temporary folder) happens."""
    raise SystemExit(128 + signum)


def main() -> None:
    """Console-script entry point."""
    # fewer cyclic collections while the imports and the engine's start make many
    # long-lived objects, and none at exit, where the memory goes back to the OS whole:
    # ≈ 0.1 s of start-up and ≈ 0.3 s of interpreter teardown (docs/performance.md)
    gc.set_threshold(10_000, 10, 10)
    signal.signal(signal.SIGTERM, _terminate)
    try:
        app()
    finally:
        gc.freeze()
