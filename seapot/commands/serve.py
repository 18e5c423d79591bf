"""`seapot serve`: the live web viewer (watch the agent, change the house from the browser)."""

from __future__ import annotations

import argparse
import signal
import time

NAME = "serve"
HELP = "start the live 3D viewer in the browser (viser) on a scenario"


def _port(text: str) -> int:
    """A TCP port number, 0..65535 (argparse prints the error as one usage line)."""
    try:
        port = int(text)
    except ValueError:
        port = -1
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port (0..65535; 0 picks a free one)")
    return port


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", nargs="?", default=None,
                        help="a scenario file (.toml), a built-in scenario (household, household-nav, taxi, "
                             "minecraft), a voxelhome env id or a house name (default: household)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to listen on (default 127.0.0.1; 0.0.0.0 exposes the viewer to the network)")
    parser.add_argument("--port", type=_port, default=8080, help="port (default 8080; 0 picks a free one)")
    parser.add_argument("--method", default=None, help="the method to start with (default: the scenario's)")
    parser.add_argument("--n", type=int, default=None, help="closure size n (SEAPoT)")
    parser.add_argument("--epsilon", type=float, default=None, help="exploration probability epsilon")
    parser.add_argument("--speed", type=float, default=6.0, help="agent steps per second (default 6)")
    parser.add_argument("--paused", action="store_true", help="start paused")
    parser.add_argument("--no-shadows", action="store_true", help="no shadows (faster in software WebGL)")


def run(args: argparse.Namespace) -> int:
    from web.app import ViewerApp
    from web.methods import method_names
    from web.scenarios import resolve_scenario
    from seapot.registry import get_method

    params = {k: v for k, v in (("n", args.n), ("epsilon", args.epsilon)) if v is not None}
    scenario = resolve_scenario(args.scenario, method=args.method, params=params)
    if scenario.method not in method_names():
        get_method(scenario.method)  # the registry's error: names the methods, suggests the closest
    app = ViewerApp(scenario, shadows=not args.no_shadows, speed=args.speed, playing=not args.paused)
    url = app.start(args.host, args.port)
    signal.signal(signal.SIGTERM, _interrupt)  # `kill` stops it as cleanly as Ctrl-C
    print(f"seapot viewer: {url}  ({scenario.title}; Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        print("seapot serve: stopping", flush=True)
    finally:
        app.close()
    return 0


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt
