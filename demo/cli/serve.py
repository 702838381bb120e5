"""`dcm-stepping serve [--host H] [--port P] [--robot R]`, also plain `dcm-stepping`: the web demo.

Binds 127.0.0.1:8080 unless asked otherwise; when the port is taken, the next free one is used
and the address printed. A host other than loopback gets a plain warning, since anyone who can
reach it controls the simulation. No public share link is ever requested. Ctrl-C stops it.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time

from dcm_stepping.robots.registry import validate_robot_argument

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8080


def add_parser(sub) -> None:
    p = sub.add_parser(
        "serve",
        help="the web demo (the default command): live simulation, controls and plots",
        description="Serve the interactive demo on http://HOST:PORT (default 127.0.0.1:8080).",
    )
    add_arguments(p)
    p.set_defaults(func=run)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default=DEFAULT_HOST, help="address to bind (default %(default)s)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help="port (default %(default)s)")
    p.add_argument(
        "--robot",
        type=validate_robot_argument,
        default="active",
        metavar="NAME|PATH",
        help="robot at start: a name or a spec file (default active)",
    )


def host_warning(host: str, loopback_hosts: tuple[str, ...]) -> str | None:
    """The warning for a host other than loopback (None for loopback)."""
    if host in loopback_hosts:
        return None
    return (
        f"WARNING: serving on {host}: anyone who can reach this address can control the "
        "simulation. Use --host 127.0.0.1 to keep it local."
    )


def run(args: argparse.Namespace) -> int:
    if not 1 <= args.port <= 65535:
        raise ValueError(f"port must be in [1, 65535], got {args.port}")
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("websockets").setLevel(logging.WARNING)
    from dcm_stepping.demo.web.app import LOOPBACK_HOSTS, DemoApp

    warning = host_warning(args.host, LOOPBACK_HOSTS)
    if warning:
        print(warning, file=sys.stderr)
    app = DemoApp(host=args.host, port=args.port, robot=args.robot)
    try:
        app.start()
        if app.port != args.port:
            print(f"port {args.port} is taken; using {app.port} instead")
        print(f"DCM stepping demo at {app.url}  (Ctrl-C to stop)", flush=True)
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        print("stopping ...", flush=True)
    finally:
        app.stop()
    return 0
