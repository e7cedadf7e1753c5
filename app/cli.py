"""`flexarm` (also `python -m app`): serve, simulate, batch, design, export, modes.

Every error is one line on stderr (``error: <what>``) and a non-zero exit: 2 for bad input (a
file, a field, an option), 1 for anything else. FLEXARM_DEBUG=1 shows the traceback instead."""

from __future__ import annotations

import json
import math
import os
import sys
import threading
from pathlib import Path
from typing import Annotated, Any

import typer
import typer.core

# OpenBLAS's thread pool turns the tiny (<= 8x8) solves of every controller design (c2d in
# python-control -> scipy.linalg.solve) into waits for its worker threads whenever the cores are
# busy, as under a class's load: a 4x4 solve took 1.1 ms instead of 49 us with both cores of the
# 2-core lab machine busy (up to 8 ms under benchmarks/load_class.py). The server has threads of
# its own. One BLAS thread per caller; read when numpy and scipy load, which is after this (every
# command imports them lazily). An explicit setting wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def _plain_usage_name(self: typer.core.TyperArgument) -> str:
    name = self.metavar or self.display_name_raw
    name = name if self.required else f"[{name}]"
    return f"{name}..." if self.nargs != 1 else name


# Typer (0.29) writes a required argument as `{scenario}` on the usage line and a `<path>` type
# beside it in the help: argument metavars are given below, so show them as they are (the
# click convention, `SCENARIO.json` / `[SCENARIO.json]`). tests/app/test_cli.py checks the text.
typer.core.TyperArgument._usage_display_name = _plain_usage_name  # type: ignore[method-assign]
typer.core.TyperArgument.display_type_rich = lambda self, ctx: None  # type: ignore[method-assign]

# plain help (no rich boxes, no `<bool>` type column), usage lines with real metavars
app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  pretty_exceptions_enable=False,
                  help="GPI control lab for a single-link flexible arm.")


class CliError(Exception):
    """Bad input: reported as one line, exit status 2."""


def _load(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CliError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise CliError(f"{path}: is a directory, not a JSON file") from None
    except UnicodeDecodeError:
        raise CliError(f"{path}: not a text (UTF-8) file") from None
    except OSError as e:
        raise CliError(f"{path}: cannot read ({e.strerror or e})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise CliError(f"{path}: malformed JSON ({e})") from None


def _write(output: Path, text: str) -> None:
    try:
        output.write_text(text)
    except IsADirectoryError:
        raise CliError(f"{output}: is a directory; give a file name for the CSV") from None
    except FileNotFoundError:
        raise CliError(f"{output}: no such directory {str(output.parent)!r}") from None
    except OSError as e:
        raise CliError(f"{output}: cannot write ({e.strerror or e})") from None


def _check_output(output: Path | None) -> None:
    """Refuse an output path that cannot be written before any work is done."""
    if output is None:
        return
    if output.is_dir():
        raise CliError(f"{output}: is a directory; give a file name for the CSV")
    if not output.parent.is_dir():
        raise CliError(f"{output}: no such directory {str(output.parent)!r}")


def _fail(msg: str) -> None:
    raise CliError(msg)


@app.command()
def serve(
    host: Annotated[str | None, typer.Option(
        metavar="ADDRESS",
        help="bind address (env FLEXARM_HOST; default 127.0.0.1, 0.0.0.0 for a LAN)")] = None,
    port: Annotated[int | None, typer.Option(
        metavar="PORT", help="port (env FLEXARM_PORT; default 8000)")] = None,
    log_level: Annotated[str, typer.Option(
        metavar="LEVEL", help="uvicorn log level: critical, error, warning, info, debug")] = "info",
) -> None:
    """Start the dashboard and API (one process, one port; the 3D view rides on it)."""
    import uvicorn
    from pydantic import ValidationError

    from .main import create_app
    from .settings import Settings

    overrides: dict[str, Any] = {}
    if host is not None:
        overrides["host"] = host
    if port is not None:
        overrides["port"] = port
    try:
        settings = Settings(**overrides)
    except ValidationError as e:
        err = e.errors()[0]
        raise CliError(f"{'.'.join(map(str, err['loc'])) or 'settings'}: {err['msg']}") from None
    if log_level.lower() not in ("critical", "error", "warning", "info", "debug", "trace"):
        raise CliError(f"--log-level: must be critical, error, warning, info or debug, got {log_level!r}")
    _check_bind(settings.host, settings.port)
    # the server answers at once; /healthz says "starting" while the kernels compile
    application = create_app(settings, warm_in_background=True)
    typer.echo(f"flexarm dashboard on http://{settings.host}:{settings.port}", err=True)
    # one worker: the 3D viewer and the jobs live in this process. On SIGTERM uvicorn stops
    # accepting, gives open connections shutdown_grace seconds, then runs the lifespan's
    # shutdown (which sets every run's cancel token and joins nothing without a bound)
    config = uvicorn.Config(application, host=settings.host, port=settings.port,
                            log_level=log_level, ws_max_size=settings.ws_max_message,
                            ws_per_message_deflate=settings.ws_deflate,
                            timeout_graceful_shutdown=math.ceil(settings.shutdown_grace))
    exit_after = settings.shutdown_grace + 4.0
    # the event loop shares the GIL with the 3D view's playback thread (CPU-bound ~10 ms per
    # 33-ms tick with 30 tabs): every socket call releases the GIL, and getting it back waited
    # up to the switch interval (5 ms by default) behind a tick. 0.5 ms: a class of 100
    # completed 76 / 89 % of its runs against 65 / 85 % at 5 ms (benchmarks/load_class.py,
    # pairs run back to back on the 2-core VM)
    sys.setswitchinterval(5e-4)

    class Server(uvicorn.Server):
        def handle_exit(self, sig: int, frame: Any) -> None:
            _exit_later(sig, exit_after)
            super().handle_exit(sig, frame)

    Server(config).run()


_exit_armed = threading.Event()


def _exit_later(sig: int, after: float) -> None:
    """Exit ``after`` seconds after the first SIGTERM/SIGINT whatever still runs (a run in a
    worker thread that ignored its cancel token would otherwise hold the interpreter's exit):
    docker stop and systemd expect a bounded stop. A clean shutdown exits long before."""
    if _exit_armed.is_set():
        return
    _exit_armed.set()

    def bomb() -> None:
        sys.stderr.write(f"flexarm: still running {after:.0f} s after signal {sig}; exiting now\n")
        sys.stderr.flush()
        os._exit(128 + sig)

    t = threading.Timer(after, bomb)
    t.daemon = True
    t.start()


@app.command()
def simulate(
    scenario: Annotated[Path, typer.Argument(metavar="SCENARIO.json",
                                             help="scenario JSON (every field optional)")],
    output: Annotated[Path | None, typer.Option("-o", "--output", metavar="FILE.csv",
                                                help="CSV file (default: stdout)")] = None,
) -> None:
    """Simulate one scenario; write the signals as CSV and print the metrics."""
    from flexarm_core import Scenario, ScenarioError
    from flexarm_core import simulate as run

    from .payloads import result_csv

    _check_output(output)
    try:
        sc = Scenario.from_dict(_load(scenario))
    except ScenarioError as e:
        _fail(str(e))
    r = run(sc)
    text = result_csv(r)
    if output is None:
        sys.stdout.write(text)
    else:
        _write(output, text)
    typer.echo(json.dumps(r.metrics, indent=2), err=True)


@app.command()
def batch(
    sweep: Annotated[Path, typer.Argument(
        metavar="SWEEP.json",
        help='a JSON object: {"base": {...scenario...}, "sweep": {"plant.tip_mass": [0.03, 0.06]}, '
             '"mode": "grid"} (grid: every combination; zip: element-wise)')],
    output: Annotated[Path | None, typer.Option("-o", "--output", metavar="FILE.csv",
                                                help="CSV file (default: stdout)")] = None,
    scheduler: Annotated[str | None, typer.Option(
        envvar="FLEXARM_DASK_SCHEDULER", metavar="tcp://HOST:PORT",
        help="run on this Dask distributed scheduler, tcp://host:port (its workers need flexarm "
             "installed) [env FLEXARM_DASK_SCHEDULER; default: this machine]")] = None,
    chunk: Annotated[int, typer.Option(
        min=1, metavar="N", help="runs per Dask task (with --scheduler)")] = 2048,
) -> None:
    """Run a sweep (grid or zip over field paths) with a progress bar; write one CSV row per run."""
    from flexarm_core import Scenario, ScenarioError, batch_metrics

    from .jobs import CHUNK, Job, expand

    _check_output(output)
    data = _load(sweep)
    if not isinstance(data, dict):
        _fail("sweep file: must be a JSON object with base, sweep and mode")
    unknown = set(data) - {"base", "sweep", "mode"}
    if unknown:
        _fail(f"{sorted(unknown)[0]}: unknown field (known: base, sweep, mode)")
    mode = data.get("mode", "grid")
    if mode not in ("grid", "zip"):
        _fail(f"mode: must be grid or zip, got {mode!r}")
    spec = data.get("sweep")
    if not isinstance(spec, dict) or not all(isinstance(v, list) for v in spec.values()):
        _fail("sweep: must map field paths to lists of values")
    try:
        base = Scenario.from_dict(data.get("base") or {})
        scenarios = expand(base, spec, mode, 1_000_000)
    except ScenarioError as e:
        _fail(str(e))
    job = Job(id="cli", mode=mode, sweep=spec, scenarios=scenarios)
    tty = sys.stderr.isatty()
    with typer.progressbar(length=job.total, label="simulating", file=sys.stderr) as bar:
        seen = [0]

        def step(n: int) -> None:
            bar.update(n)
            seen[0] += n
            if not tty:  # click draws no bar into a pipe or a log: print the progress as lines
                print(f"simulating {seen[0]}/{job.total} ({100 * seen[0] // job.total}%)",
                      file=sys.stderr)

        if scheduler:
            from .cluster import ClusterError, DaskBatch

            typer.echo(f"on the Dask cluster at {scheduler}", err=True)
            cluster = DaskBatch(scheduler, chunk)
            try:
                mets = cluster.run(scenarios, progress=step)
            except ClusterError as e:
                _fail(str(e))
            finally:
                cluster.close()
            assert mets is not None  # no cancel here
            job.add(0, mets)
        else:
            for start in range(0, job.total, CHUNK):
                part = batch_metrics(scenarios[start : start + CHUNK])
                job.add(start, part)
                step(len(part))
    text = job.csv()
    if output is None:
        sys.stdout.write(text)
    else:
        _write(output, text)
        typer.echo(f"{job.total} runs -> {output}", err=True)


@app.command()
def design(
    scenario: Annotated[Path | None, typer.Argument(metavar="SCENARIO.json",
                                                    help="scenario JSON (default: the paper's)")] = None,
    outer_pole: Annotated[float | None, typer.Option(metavar="A", help="outer pole a [rad/s]")] = None,
    inner_pole: Annotated[float | None, typer.Option(metavar="P", help="inner pole p [rad/s]")] = None,
    design_tip_mass: Annotated[float | None, typer.Option(metavar="KG",
                                                          help="tip mass the design assumes [kg]")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print the /api/v1/design payload")] = False,
) -> None:
    """Print the two GPI controllers in the paper's form, (29)-(32)."""
    from flexarm_core import Scenario, ScenarioError, design_gpi

    from .payloads import design_payload, dumps

    try:
        sc = Scenario.from_dict(_load(scenario) if scenario else {})
        changes = {k: v for k, v in (("controller.outer_pole", outer_pole),
                                     ("controller.inner_pole", inner_pole),
                                     ("controller.design_tip_mass", design_tip_mass)) if v is not None}
        sc = sc.replace(**changes)
    except ScenarioError as e:
        _fail(str(e))
    if as_json:
        typer.echo(dumps(design_payload(sc)).decode())
        return
    d = design_gpi(sc.plant, sc.controller, sc.sample_time)
    g2, g1, g0 = d.gamma
    a3, a2, a1, a0 = d.alpha
    typer.echo(f"a = {d.a:g}, p = {d.p:g}, omega0 = {d.omega0:.4g} rad/s, A = {d.A:.4g}, B = {d.B:.4g}")
    typer.echo("(29) (theta_m - theta_m*)/(theta_t* - theta_t) = "
               f"({g1:.4g} s {_sgn(g0)} {abs(g0):.4g}) / (s + {g2:.4g})")
    typer.echo(f"(30) theta_m* = {1 / d.w2:.3e} theta_t*'' + theta_t*")
    typer.echo("(31) (u_c - u_c*)/(theta_mr* - theta_m) = "
               f"({a2:.3e} s^2 + {a1:.3e} s + {a0:.3e}) / (s (s + {a3:.5g}))")
    typer.echo(f"(32) u_c* = {1 / d.A:.3e} theta_m*'' + {d.B / d.A:.4g} theta_m*'")
    typer.echo(f"discrete ({d.method}, Ts = {d.sample_time:g} s): "
               f"outer {_dtf(d.outer_d)}; inner {_dtf(d.inner_d)}")


@app.command()
def modes(
    scenario: Annotated[Path | None, typer.Argument(help="scenario JSON (default: the paper's)")] = None,
    beam_mass: Annotated[float | None, typer.Option(help="plant.beam_mass [kg]")] = None,
    n_modes: Annotated[int | None, typer.Option("--modes", help="plant.modes (1..4)")] = None,
    peaks: Annotated[bool, typer.Option(help="also run the Fig. 4(b) periodogram experiment")] = False,
) -> None:
    """The true arm's natural frequencies [rad/s] (SPEC 8): hub locked and hub free, one per
    mode, beside the design's omega_0; --peaks adds the periodogram's peaks of a free ringing.
    Loads in a scenario file (``disturbances``) run with `flexarm simulate`."""
    from flexarm_core import Scenario, ScenarioError, design_gpi, free_oscillation_peaks, plant_frequencies

    data = _load(scenario) if scenario is not None else {}
    if not isinstance(data, dict):
        _fail("scenario: must be an object")
    changes: dict[str, Any] = {}
    if beam_mass is not None:
        changes["plant.beam_mass"] = beam_mass
    if n_modes is not None:
        changes["plant.modes"] = n_modes
    try:
        sc = Scenario.from_dict(data)
        sc = sc.replace(**changes) if changes else sc
    except ScenarioError as e:
        _fail(str(e))
    f = plant_frequencies(sc.plant)
    w0 = design_gpi(sc.plant, sc.controller, sc.sample_time).omega0
    typer.echo(f"design omega0       {w0:10.3f} rad/s")
    typer.echo("mode   clamped [rad/s]   hub free [rad/s]")
    for i, (c, fr) in enumerate(zip(f["clamped_frequencies"], f["free_frequencies"], strict=True)):
        typer.echo(f"{i + 1:4d} {c:17.3f} {fr:18.3f}")
    if peaks:
        pk = free_oscillation_peaks(sc.plant)
        typer.echo("periodogram peaks   " + ", ".join(f"{w:.3f}" for w in pk) + " rad/s")


def _check_bind(host: str, port: int) -> None:
    """A taken port or an address not on this machine, as one line before anything starts
    (uvicorn would log it over several lines after the app is built)."""
    import socket

    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as e:
        raise CliError(f"--host: cannot resolve {host!r} ({e.strerror})") from None
    family, _, _, _, addr = infos[0]
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as uvicorn does
        try:
            s.bind(addr)
        except OSError as e:
            raise CliError(f"cannot listen on {host}:{port}: {e.strerror or e}") from None


def _sgn(v: float) -> str:
    return "-" if v < 0 else "+"


def _dtf(tf: Any) -> str:
    import numpy as np

    num = np.atleast_1d(np.squeeze(tf.num[0][0]))
    den = np.atleast_1d(np.squeeze(tf.den[0][0]))
    return f"num {[float(f'{v:.6g}') for v in num]} den {[float(f'{v:.6g}') for v in den]}"


from .cli_export import export_command  # noqa: E402  (its own module: independent of the above)

app.command("export")(export_command)


def main(argv: list[str] | None = None) -> None:
    """Run the command line; every error ends as one line on stderr and a non-zero exit."""
    debug = os.environ.get("FLEXARM_DEBUG", "").lower() in ("1", "true", "yes")
    try:
        code = app(args=argv, prog_name="flexarm", standalone_mode=False)
    except CliError as e:
        _error(str(e), 2)
    except typer.TyperException as e:  # typer's (vendored click's) usage and parameter errors
        ctx = getattr(e, "ctx", None)
        if type(e).__name__ == "NoArgsIsHelpError":  # `flexarm` alone: the overview
            typer.echo(e.format_message(), err=True)
            sys.exit(2)
        hint = f" (see {ctx.command_path} --help)" if ctx is not None else ""
        _error(f"{e.format_message()}{hint}", e.exit_code)
    except (typer.Abort, KeyboardInterrupt):
        _error("interrupted", 130)
    except Exception as e:
        if debug:
            raise
        _error(f"{type(e).__name__}: {e} (FLEXARM_DEBUG=1 shows where)", 1)
    sys.exit(code if isinstance(code, int) else 0)


def _error(msg: str, code: int) -> None:
    line = " ".join(msg.split())  # one line, whatever the message held
    typer.echo(f"error: {line}", err=True)
    sys.exit(code)


if __name__ == "__main__":
    main()
