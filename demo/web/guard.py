"""What the web server lets in: no share link, no page from another site, only value changes.

viser (1.x) trusts its websocket: any client may ask the server to open a public share link
(`ShareUrlRequest`, even with the page's share button hidden), any web page the user visits may
open a websocket to 127.0.0.1 and drive the demo (browsers do not apply the same-origin rule to
websockets), and a GUI update may set any property of a control, e.g. its callbacks, not just
its value. `harden` closes the three:

- share links: `request_share_url` is replaced on the server object, so a request is logged
  and refused, and no tunnel is ever opened;
- cross-site pages: a websocket whose `Origin` is not the page's own host (the `Host` header),
  or, on a loopback server, whose `Host` is not a loopback name (DNS rebinding), is closed
  before its first message is read; clients that send no `Origin` (scripts, not browsers) are
  let in: on loopback they run on this machine anyway;
- GUI updates: only `{"value": v}` for a known control (the shared panel's, or the sending
  page's own: never another page's), with v of the control's own type (a
  number for a slider, a bool for a checkbox or button, a string for a dropdown), reaches
  viser, which would otherwise raise casting it; ranges are the commands' business. A camera
  report with a non-finite number is dropped too (the camera follows the robot from it).

Two more, for a server on the network (`demo.web.access`): a websocket without a valid token is
refused (its handshake by the token check, and again here), and a viewer's connection passes its
camera and the few controls of its own page (`WebGuard.view_only_uuids`: the Learn tab's topic,
the camera follow) and nothing else, whatever its page sends.

Path traversal in HTTP requests is refused by viser itself; `tests/test_security.py` checks it.
The origin, token, role and GUI guards wrap viser's internal message dispatch (`_websock_server`);
`WebGuard.complete` says whether they are in place (a test fails if a viser release moves it).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass, field
from urllib.parse import urlsplit

import viser
from viser import _messages

from dcm_stepping.demo.web.access import Access, Role, install_token_check, offered_tokens

log = logging.getLogger(__name__)
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "::1")  # the hosts served without a token
POLICY_VIOLATION = 1008  # websocket close code
NOTIFY_MIN_INTERVAL_S = 1.0  # per client, for refused GUI updates
_UNKNOWN = object()


@dataclass
class WebGuard:
    """Counts what the guards turned away (read from any thread; written on viser's loop), and
    each live client's role and whether it may only watch."""

    loopback: bool
    access: Access = field(default_factory=Access)
    share_requests: int = 0
    refused_updates: int = 0
    refused_connections: int = 0
    refused_viewer_messages: int = 0
    installed: list[str] = field(default_factory=list)
    view_only_uuids: set[str] = field(default_factory=set)  # controls a viewer may change
    _roles: dict[int, Role] = field(default_factory=dict)
    _read_only: set[int] = field(default_factory=set)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    @property
    def complete(self) -> bool:
        wanted = {"share", "origin", "gui"} | (set() if self.access.open else {"token"})
        return wanted <= set(self.installed)

    def role_of(self, client_id: int) -> Role | None:
        with self._lock:
            return self._roles.get(client_id)

    def read_only(self, client_id: int) -> bool:
        with self._lock:
            return client_id in self._read_only

    def set_read_only(self, client_id: int, read_only: bool) -> None:
        with self._lock:
            if client_id not in self._roles:
                return  # gone already
            if read_only:
                self._read_only.add(client_id)
            else:
                self._read_only.discard(client_id)

    def _admit(self, client_id: int, role: Role) -> None:
        with self._lock:
            self._roles[client_id] = role
            if role is Role.VIEWER:  # until the app gives it a robot of its own
                self._read_only.add(client_id)

    def _forget(self, client_id: int) -> None:
        with self._lock:
            self._roles.pop(client_id, None)
            self._read_only.discard(client_id)


def _host_of(netloc: str) -> tuple[str, str]:
    """(host, port) of "host:port", "[v6]:port" or "host"; ("", "") if malformed."""
    try:
        parts = urlsplit("//" + netloc)
        return (parts.hostname or "").lower(), str(parts.port or "")
    except ValueError:
        return "", ""


def connection_allowed(origin: str | None, host: str | None, loopback: bool) -> tuple[bool, str]:
    """Whether a websocket with these `Origin` and `Host` headers may connect, and why not."""
    host_name, host_port = _host_of(host or "")
    if loopback and host is not None and host_name not in LOOPBACK_NAMES:
        return False, f"Host {host!r} is not a loopback name (DNS rebinding?)"
    if origin is None:
        return True, ""
    try:
        parts = urlsplit(origin)
        origin_name, origin_port = (parts.hostname or "").lower(), str(parts.port or "")
    except ValueError:
        return False, f"malformed Origin {origin!r}"
    if parts.scheme not in ("http", "https") or (origin_name, origin_port) != (
        host_name,
        host_port,
    ):
        return False, f"Origin {origin!r} is not this server ({host!r})"
    return True, ""


def _kind(value: object) -> type | None:
    if isinstance(value, bool):
        return bool
    if isinstance(value, (int, float)):
        return float  # JavaScript sends 1 for 1.0
    if isinstance(value, str):
        return str
    return None


def same_kind(value: object, current: object) -> bool:
    """Whether `value` can replace a control's `current` value (the commands check ranges)."""
    if isinstance(current, tuple):
        return (
            isinstance(value, (list, tuple))
            and len(value) == len(current)
            and all(same_kind(v, c) for v, c in zip(value, current, strict=True))
        )
    return _kind(value) is not None and _kind(value) is _kind(current)


def gui_update_allowed(message: _messages.GuiUpdateMessage, current_value) -> bool:
    """What a viser page sends when a control changes: `{"value": v}` for a control's uuid,
    `current_value(uuid)` the control's value (`_UNKNOWN` for no such control)."""
    updates = message.updates
    if not (isinstance(message.uuid, str) and isinstance(updates, dict)):
        return False
    if set(updates) != {"value"}:
        return False
    current = current_value(message.uuid)
    return current is not _UNKNOWN and same_kind(updates["value"], current)


def harden(server: viser.ViserServer, loopback: bool, access: Access | None = None) -> WebGuard:
    """Install the guards of the module docstring on a started `server`; `access`: the tokens
    asked for (none by default)."""
    guard = WebGuard(loopback, access or Access())
    _refuse_share_links(server, guard)
    if not guard.access.open:
        if install_token_check(server.get_port(), guard.access):
            guard.installed.append("token")
        else:
            log.warning("viser internals changed: the page's token check is not installed")
    websock = getattr(server, "_websock_server", None)
    if websock is None or not isinstance(getattr(websock, "_live_connections", None), dict):
        log.warning("viser internals changed: origin and GUI-update guards not installed")
        return guard
    handles = getattr(server.gui, "_gui_input_handle_from_uuid", None)
    if not isinstance(handles, dict):
        log.warning("viser internals changed: origin and GUI-update guards not installed")
        return guard

    def current_value(client_id: int, uuid: str):
        """The value of control `uuid`: the shared GUI's, or `client_id`'s own page's."""
        handle = handles.get(uuid)
        if handle is None:
            client = server.get_clients().get(client_id)
            own = getattr(client.gui, "_gui_input_handle_from_uuid", {}) if client else {}
            handle = own.get(uuid)
        return _UNKNOWN if handle is None else handle.value

    last_told: dict[int, float] = {}

    def tell(client_id: int, text: str) -> None:
        now = time.monotonic()
        client = server.get_clients().get(client_id)
        if client is None or now - last_told.get(client_id, -1e9) < NOTIFY_MIN_INTERVAL_S:
            return
        last_told[client_id] = now
        client.add_notification("Refused", text, color="red", auto_close_seconds=6.0)

    _guard_messages(websock, guard, current_value, tell)
    websock.on_client_disconnect(lambda connection: last_told.pop(connection.client_id, None))
    return guard


def _refuse_share_links(server: viser.ViserServer, guard: WebGuard) -> None:
    def refuse(*_args, **_kwargs) -> None:
        guard.share_requests += 1
        log.warning("a client asked for a public share link: refused (this demo never opens one)")
        return None

    server.request_share_url = refuse  # the ShareUrlRequest handler looks it up on the object
    guard.installed.append("share")


async def _drop(_client_id, _message) -> None:
    return None


def finite_numbers(message) -> bool:
    """Whether every number in a camera message is finite."""
    for name in ("wxyz", "position", "look_at", "up_direction", "fov", "near", "far"):
        value = getattr(message, name, None)
        values = value if isinstance(value, (tuple, list)) else (value,)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
            return False
    return True


def verdict(guard: WebGuard, client_id: int, message, current_value) -> str | None:
    """Why `message` from `client_id` is dropped ("camera", "viewer", "gui"), or None."""
    if isinstance(message, _messages.ViewerCameraMessage):
        return None if finite_numbers(message) else "camera"
    if guard.read_only(client_id):
        if not (
            isinstance(message, _messages.GuiUpdateMessage)
            and message.uuid in guard.view_only_uuids
        ):
            return "viewer"
    if isinstance(message, _messages.GuiUpdateMessage) and not gui_update_allowed(
        message, lambda uuid: current_value(client_id, uuid)
    ):
        return "gui"
    return None


def _guard_messages(websock, guard: WebGuard, current_value, tell) -> None:
    """Every incoming message passes `dispatch` (the shared GUI's handlers; viser looks the
    method up on the object for each message) and `checked` (its own page's handlers); a
    refused connection's messages are dropped there and on the connection. Both see each
    message: `checked` counts what it drops, `dispatch` drops the same silently."""
    refused: set[int] = set()
    live = websock._live_connections
    server_dispatch = websock._handle_incoming_message

    async def check(connection) -> None:
        ws = live.get(connection.client_id)
        if ws is None:
            return
        headers = ws.request.headers
        allowed, why = connection_allowed(
            headers.get("Origin"), headers.get("Host"), guard.loopback
        )
        port = websock._port
        role = guard.access.role(offered_tokens(ws.request.path, headers, port))
        if allowed and role is None:
            allowed, why = False, "no valid token"
        if allowed:
            guard._admit(connection.client_id, role)
            per_connection = connection._handle_incoming_message

            async def checked(client_id, message) -> None:
                why_not = verdict(guard, client_id, message, current_value)
                if why_not is None:
                    await per_connection(client_id, message)
                    return
                if why_not == "viewer":
                    guard.refused_viewer_messages += 1
                    tell(client_id, "this page only watches: its controls change nothing")
                elif why_not == "gui":
                    guard.refused_updates += 1
                    if guard.refused_updates <= 10 or guard.refused_updates % 1000 == 0:
                        log.warning(
                            "GUI update refused (%d so far): %.200r",
                            guard.refused_updates,
                            message.updates,
                        )
                    tell(
                        client_id,
                        "a control change that this page cannot send (wrong type or property)"
                        " was ignored",
                    )

            connection._handle_incoming_message = checked
            return
        refused.add(connection.client_id)
        connection._handle_incoming_message = _drop  # messages already buffered, too
        guard.refused_connections += 1
        log.warning("websocket refused: %s", why)
        await ws.close(POLICY_VIOLATION, "connection refused")

    async def dispatch(client_id, message) -> None:
        if client_id in refused or verdict(guard, client_id, message, current_value):
            return
        await server_dispatch(client_id, message)

    def gone(connection) -> None:
        refused.discard(connection.client_id)
        guard._forget(connection.client_id)

    websock._handle_incoming_message = dispatch
    websock._client_connect_cb.insert(0, check)  # before viser's own: nothing is read before
    websock.on_client_disconnect(gone)
    guard.installed += ["origin", "gui"]
