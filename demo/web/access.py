"""Who may open the demo, and as what: a presenter's token and a viewer's token, as Jupyter does.

On a host other than loopback, `dcm-stepping serve` asks every page for a token: the URL it
prints carries it (`http://host:port/?token=...`). The page request that carries a valid token
gets it back as a cookie (`HttpOnly`, `SameSite=Strict`, this port's name), which the browser
then sends with the page's websocket (viser's page drops the query string from the websocket's
URL, so the query alone would not reach it). A script may put `?token=` on the websocket URL
itself. Without a valid token the page is answered 403 and the websocket handshake refused,
before anything of the demo is sent. Tokens are compared in constant time (`hmac`) and never
logged.

Two tokens, two roles: the presenter's drives the shared robot; the viewer's shows the same
robot, plots and notes with every control disabled (and refused by the server), or, with
`--sessions`, gives its holder a robot of their own while the machine holds them.

viser (1.x) answers HTTP in a `process_request` hook of its websockets server, which it does not
expose: `install_token_check` finds that server by its port and wraps the hook.
"""

from __future__ import annotations

import enum
import gc
import hmac
import os
import re
import secrets
from dataclasses import dataclass
from http import HTTPStatus
from http.cookies import CookieError, SimpleCookie
from urllib.parse import parse_qs, urlsplit

TOKEN_ENV = "DCM_STEPPING_TOKEN"
VIEWER_TOKEN_ENV = "DCM_STEPPING_VIEWER_TOKEN"
TOKEN_PATTERN = re.compile(r"[A-Za-z0-9_~.-]{16,256}")  # URL-safe, at least 16 characters
PAGE_PATHS = ("/", "/index.html")
REFUSED_PAGE = (
    "This demo asks for a token: open the address that `dcm-stepping serve` printed "
    "(it ends in ?token=...).\n"
)


class Role(enum.Enum):
    PRESENTER = "presenter"  # drives the shared robot
    VIEWER = "viewer"  # watches it (or, with --sessions, drives a robot of its own)


def new_token() -> str:
    return secrets.token_urlsafe(24)  # 32 characters, 192 random bits


def check_token(token: str, what: str = "token") -> str:
    """`token` if it can go into a URL as it is and is long enough; ValueError otherwise."""
    if not TOKEN_PATTERN.fullmatch(token):
        raise ValueError(
            f"{what} must be 16 to 256 characters of A-Z, a-z, 0-9 and _~.- (it goes into a URL)"
        )
    return token


def _same(offered: str, token: str) -> bool:
    return hmac.compare_digest(offered.encode("utf-8", "replace"), token.encode("utf-8"))


@dataclass(frozen=True)
class Access:
    """The tokens a server asks for; `presenter_token` None: none (loopback, or --no-token),
    every page is a presenter."""

    presenter_token: str | None = None
    viewer_token: str | None = None

    def __post_init__(self) -> None:
        if self.presenter_token is None and self.viewer_token is not None:
            raise ValueError("a viewer token needs a presenter token")
        if self.presenter_token is not None:
            check_token(self.presenter_token)
        if self.viewer_token is not None:
            check_token(self.viewer_token, "viewer token")
            if self.viewer_token == self.presenter_token:
                raise ValueError("the viewer token must differ from the presenter's")

    @property
    def open(self) -> bool:
        return self.presenter_token is None

    def role(self, offered: list[str]) -> Role | None:
        """The role that one of the `offered` tokens gives, or None (no valid token)."""
        if self.presenter_token is None:
            return Role.PRESENTER
        found = None
        for token in offered:  # every comparison is made: no early exit on a match
            if _same(token, self.presenter_token):
                found = found or Role.PRESENTER
            elif self.viewer_token is not None and _same(token, self.viewer_token):
                found = found or Role.VIEWER
        return found

    def url(self, base: str, role: Role) -> str:
        """The address to give a `role`'s holder (`base` without the token if none is asked)."""
        token = self.presenter_token if role is Role.PRESENTER else self.viewer_token
        return base if token is None else f"{base}/?token={token}"


def make_access(
    token: str | None, viewer_token: str | None, no_token: bool, loopback: bool
) -> Access:
    """The tokens for `serve`: given ones (option, else environment), else new random ones on
    a host other than loopback; none with `no_token`, or on loopback unless one is given."""
    token = token or os.environ.get(TOKEN_ENV) or None
    viewer_token = viewer_token or os.environ.get(VIEWER_TOKEN_ENV) or None
    if no_token:
        if token or viewer_token:
            raise ValueError("--no-token and a token: choose one")
        return Access()
    if token is None and viewer_token is None and loopback:
        return Access()
    return Access(token or new_token(), viewer_token or new_token())


def cookie_name(port: int) -> str:
    return f"dcm_stepping_token_{port}"  # cookies ignore the port: one name per server


def offered_tokens(path: str, headers, port: int) -> list[str]:
    """The tokens a request offers: `?token=` of its URL and this server's cookie."""
    offered = parse_qs(urlsplit(path).query).get("token", [])[:4]
    cookie = SimpleCookie()
    try:
        cookie.load(headers.get("Cookie", "") or "")
    except CookieError:
        return offered
    morsel = cookie.get(cookie_name(port))
    return offered if morsel is None else [*offered, morsel.value]


def _websockets_server(port: int):
    """viser's websockets server object listening on `port` (None if not found)."""
    from websockets.asyncio.server import Server

    for candidate in gc.get_objects():
        if isinstance(candidate, Server) and candidate.server is not None:
            sockets = candidate.server.sockets or ()
            if any(s.getsockname()[1] == port for s in sockets):
                return candidate
    return None


def install_token_check(port: int, access: Access) -> bool:
    """Refuse the page and the websocket handshake without a valid token; hand the page's
    token back as a cookie. False if viser's server could not be found (nothing installed)."""
    server = _websockets_server(port)
    if server is None:
        return False
    serve_files = server.process_request
    name = cookie_name(port)

    def process_request(connection, request):
        role = access.role(offered_tokens(request.path, request.headers, port))
        upgrade = request.headers.get("Upgrade", "").lower() == "websocket"
        if role is None and (upgrade or urlsplit(request.path).path in PAGE_PATHS):
            return connection.respond(HTTPStatus.FORBIDDEN, REFUSED_PAGE)
        response = serve_files(connection, request) if serve_files is not None else None
        query = parse_qs(urlsplit(request.path).query).get("token", [])
        if response is not None and response.status_code == HTTPStatus.OK and query:
            given = access.role(query[:1])
            if given is not None:
                response.headers["Set-Cookie"] = (
                    f"{name}={query[0]}; Path=/; HttpOnly; SameSite=Strict"
                )
        return response

    server.process_request = process_request
    return True
