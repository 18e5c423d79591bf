"""`seapot serve`: the live web viewer (watch the agent, change the house from the browser).

Settings of the scenario are changed as `seapot run` changes them, with `--set key=value`
(e.g. `--set agent.n=4 --set agent.active_epsilon=0.05`), checked by the scenario loader; a
value it refuses is one line and exit status 2.

Anyone who can open the page can edit the house. On this machine only (the default host) no
token is asked; with `--host` any other address a token is required, printed in the address
(`http://host:port/?token=...`, as Jupyter does), unless `--no-token`; either way a warning
says who can reach it. Websockets from pages of other sites are refused (`--allow-origin` adds
one). docs/security.md says more.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time

from seapot.scenario.limits import terminal_safe

NAME = "serve"
HELP = "start the live 3D viewer in the browser (viser) on a scenario"
SPEED_RANGE = (1, 200)  # web.app.SPEED_RANGE (not imported here: `seapot --help` stays light)


def _port(text: str) -> int:
    """A TCP port number, 0..65535 (argparse prints the error as one usage line)."""
    try:
        port = int(text)
    except ValueError:
        port = -1
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port (0..65535; 0 picks a free one)")
    return port


def check_speed(speed: float) -> float:
    """Agent steps per second, within the viewer's slider range.

    Raises:
        ConfigError: outside it (the CLI prints one line).
    """
    from seapot.exceptions import ConfigError

    lo, hi = SPEED_RANGE
    if not lo <= speed <= hi:
        raise ConfigError(f"--speed {speed:g} is not a speed the viewer runs at ({lo}..{hi} steps per second)")
    return speed


class _Gone(argparse.Action):
    """An option `seapot serve` no longer has: `run` says how to say it now, in one line."""

    def __call__(self, parser, namespace, values, option_string=None):
        key = {"--n": "agent.n", "--epsilon": "agent.active_epsilon"}[option_string]
        namespace.gone = f"{option_string} is gone: use --set {key}={values} (as seapot run does)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", nargs="?", default=None,
                        help="a scenario file (.toml), a built-in scenario (household, household-nav, taxi, "
                             "minecraft), a voxelhome env id or a house name (default: household)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to listen on (default 127.0.0.1; 0.0.0.0 exposes the viewer to the network, "
                             "with a token in its address)")
    parser.add_argument("--token", default=None,
                        help="the token the page's address must carry (default: a fresh one when --host is not "
                             "this machine only, none on 127.0.0.1)")
    parser.add_argument("--no-token", action="store_true",
                        help="no token even when other machines can reach the viewer: anyone who can reach it "
                             "can edit (only on a network you trust)")
    parser.add_argument("--allow-origin", dest="origins", action="append", default=[], metavar="ORIGIN",
                        help="also accept the websocket from pages of this origin, e.g. https://viewer.example.org "
                             "behind a proxy (repeatable; the server's own addresses are always accepted)")
    parser.add_argument("--port", type=_port, default=8080, help="port (default 8080; 0 picks a free one)")
    parser.add_argument("--method", default=None, help="the method to start with (default: the scenario's)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a value of the scenario, e.g. --set agent.n=4 --set agent.active_epsilon=0.05 "
                             "(repeatable; values in TOML syntax; as seapot run)")
    parser.add_argument("--compare", action="store_true",
                        help="run R-MAX without transfer (or --compare-with's method) beside the agent, "
                             "as a ghost on the same edits")
    parser.add_argument("--compare-with", default="rmax", metavar="METHOD",
                        help="the ghost's method (default rmax; no_subspace shows what the sub-spaces add)")
    parser.add_argument("--speed", type=float, default=6.0,
                        help=f"agent steps per second ({SPEED_RANGE[0]}..{SPEED_RANGE[1]}, default 6)")
    parser.add_argument("--paused", action="store_true", help="start paused")
    parser.add_argument("--no-shadows", action="store_true", help="no shadows (faster in software WebGL)")
    parser.add_argument("--save-dir", default="viewer-saves", metavar="DIR",
                        help="where the page's Save as scenario and Export run write (default viewer-saves/ here; "
                             "the page never chooses a path)")
    for old in ("--n", "--epsilon"):
        parser.add_argument(old, action=_Gone, help=argparse.SUPPRESS)
    parser.set_defaults(gone=None)


def run(args: argparse.Namespace) -> int:
    from web import precompile

    precompile.shared().start()  # first: numba's compiling (if any) overlaps everything below
    from seapot.exceptions import ConfigError
    from seapot.registry import get_method
    from web.app import ViewerApp
    from web.methods import method_names
    from web.scenarios import resolve_scenario

    from web.gate import AUTO, is_loopback

    if args.gone:
        raise ConfigError(args.gone)
    if args.token is not None and args.no_token:
        raise ConfigError("--token and --no-token contradict each other; give one")
    if args.token is not None and not args.token.strip():
        raise ConfigError("--token needs a value (or --no-token for none)")
    check_speed(args.speed)
    scenario = resolve_scenario(args.scenario, method=args.method, overrides=args.overrides)
    if scenario.method not in method_names():
        get_method(scenario.method)  # the registry's error: names the methods, suggests the closest
    for w in scenario.file.warnings:
        print(f"warning: {terminal_safe(w)}", file=sys.stderr)
    app = ViewerApp(scenario, shadows=not args.no_shadows, speed=args.speed, playing=not args.paused,
                    compare=args.compare, save_dir=args.save_dir,
                    compare_with=args.compare_with)
    token = None if args.no_token else (args.token.strip() if args.token is not None else AUTO)
    # The page is up; the agent is prepared behind it.
    url = app.start(args.host, args.port, wait=False, token=token, origins=tuple(args.origins))
    signal.signal(signal.SIGTERM, _interrupt)  # `kill` stops it as cleanly as Ctrl-C
    query = f"/?token={app.token}" if app.token else ""
    where = f"  (listening on all interfaces; on this machine http://127.0.0.1:{app.port}{query})" \
        if args.host in ("0.0.0.0", "::", "") else ""
    if not is_loopback(args.host):
        if app.token:
            print(f"warning: --host {args.host}: other machines can reach this viewer; anyone with its address "
                  f"(it holds the token) can watch and edit the house", file=sys.stderr, flush=True)
        else:
            print(f"warning: --host {args.host} --no-token: anyone who can reach port {app.port} can watch and "
                  f"edit the house", file=sys.stderr, flush=True)
    print(f"seapot viewer: {url}{where}  ({terminal_safe(scenario.title)}; Ctrl-C to stop)", flush=True)
    try:
        app.wait_ready()
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        print("seapot serve: stopping", flush=True)
    finally:
        app.close()
    return 0


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt
