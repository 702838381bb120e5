"""`dcm-stepping serve [--host H] [--port P] [--robot R] [--sessions N] [--token T | --no-token]`,
also plain `dcm-stepping`: the web demo.

Binds 127.0.0.1:8080 unless asked otherwise; when the port is taken, the next free one is used
and the address printed. On a host other than loopback every page needs a token, as in Jupyter:
a random one is made (or `--token`, else $DCM_STEPPING_TOKEN, is taken) and the address that
carries it printed, once for the presenter, who drives the shared robot, and once for viewers
(`--viewer-token`, $DCM_STEPPING_VIEWER_TOKEN), who watch it, or with `--sessions N` get a robot
of their own while the machine holds them. `--no-token` serves a trusted network without any,
with a warning: then everyone drives. No public share link is ever requested. Ctrl-C stops it.
"""

from __future__ import annotations

import argparse
import logging
import socket
import sys
import time

from dcm_stepping.demo.exercise.cli import add_exercise_argument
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
    p.add_argument(
        "--sessions",
        type=int,
        default=0,
        metavar="N",
        help="give up to N pages (viewers; everyone without a token) a robot of their own, each "
        "in a process of its own, one at a time while every robot keeps up with real time "
        "(default 0: one shared robot)",
    )
    p.add_argument(
        "--token",
        help="the presenter's token (default: $DCM_STEPPING_TOKEN, else a random one on a host "
        "other than loopback)",
    )
    p.add_argument(
        "--viewer-token",
        help="the viewers' token (default: $DCM_STEPPING_VIEWER_TOKEN, else a random one)",
    )
    add_exercise_argument(p)
    p.add_argument(
        "--allow-exercises",
        action="store_true",
        help="allow --exercise on a host other than loopback (the file's Python runs in the "
        "server, and a page can drive the robot on it)",
    )
    p.add_argument(
        "--no-token",
        action="store_true",
        help="ask no token on a host other than loopback (a trusted network only)",
    )


def host_warning(host: str, loopback_hosts: tuple[str, ...], token: bool = False) -> str | None:
    """The warning for a host other than loopback served without a token (None otherwise)."""
    if host in loopback_hosts or token:
        return None
    return (
        f"WARNING: serving on {host} without a token: anyone who can reach this address can "
        "control the simulation. Use --host 127.0.0.1 to keep it local, or drop --no-token."
    )


WILDCARD_HOSTS = ("0.0.0.0", "::", "")


def address_for_others(host: str) -> str:
    """The address others would type for a server bound to `host`: for all interfaces, this
    machine's address on its outgoing interface (no packet is sent), else its name."""
    if host not in WILDCARD_HOSTS:
        return host
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("192.0.2.1", 9))  # TEST-NET-1: only picks the interface
            return s.getsockname()[0]
    except OSError:
        return socket.gethostname()


def run(args: argparse.Namespace) -> int:
    if not 1 <= args.port <= 65535:
        raise ValueError(f"port must be in [1, 65535], got {args.port}")
    from dcm_stepping.demo.web.access import Role, make_access
    from dcm_stepping.demo.web.app import MAX_SESSIONS, DemoApp
    from dcm_stepping.demo.web.guard import LOOPBACK_NAMES

    if not 0 <= args.sessions <= MAX_SESSIONS:
        raise ValueError(f"--sessions must be in [0, {MAX_SESSIONS}], got {args.sessions}")
    loopback = args.host in LOOPBACK_NAMES
    if args.exercise is not None and not loopback and not args.allow_exercises:
        raise ValueError(
            f"--exercise runs {args.exercise}'s Python in the server; serving on {args.host} "
            "(not loopback), add --allow-exercises if everyone who can reach it may, or serve "
            "on 127.0.0.1"
        )
    if args.exercise is not None and args.sessions:
        raise ValueError("--exercise runs one robot in the server: drop --sessions")
    access = make_access(args.token, args.viewer_token, args.no_token, loopback)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("websockets").setLevel(logging.WARNING)
    warning = host_warning(args.host, LOOPBACK_NAMES, token=not access.open)
    if warning:
        print(warning, file=sys.stderr)
    app = DemoApp(
        host=args.host,
        port=args.port,
        robot=args.robot,
        access=access,
        sessions=args.sessions,
        exercise=args.exercise,
    )
    try:
        app.start()
        if app.port != args.port:
            print(f"port {args.port} is taken; using {app.port} instead")
        url = app.url.replace(f"//{args.host}:", f"//{address_for_others(args.host)}:", 1)
        if access.open:
            print(f"DCM stepping demo at {url}  (Ctrl-C to stop)", flush=True)
        else:
            print("DCM stepping demo (Ctrl-C to stop); give out these addresses:")
            print(f"  presenter: {access.url(url, Role.PRESENTER)}")
            what = "own robots, then watching" if args.sessions else "watching"
            print(f"  viewers ({what}): {access.url(url, Role.VIEWER)}", flush=True)
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        print("stopping ...", flush=True)
    finally:
        app.stop()
    return 0
