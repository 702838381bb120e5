"""Who can reach the demo and what they get: loopback only, no files outside the page's assets,
no share link, no page from another site, and no GUI message that sets more than a value.

Raw sockets for HTTP (so that no client normalises `..` or percent escapes away) and a
websocket client that sends what a page could (`tests/viser_ws.py`).
"""

from __future__ import annotations

import socket
import time
from pathlib import Path

import pytest
import viser
from viser_ws import CAMERA, ViserWsClient, page_view
from websockets.exceptions import ConnectionClosed

from dcm_stepping.demo.cli.serve import DEFAULT_HOST, host_warning
from dcm_stepping.demo.sim import commands as cmd
from dcm_stepping.demo.web.guard import LOOPBACK_NAMES as LOOPBACK_HOSTS
from dcm_stepping.demo.web.guard import connection_allowed

INDEX_HTML = (Path(viser.__file__).parent / "client" / "build" / "index.html").read_bytes()
TRAVERSALS = (
    "/../../etc/passwd",
    "/../../../../../../../../etc/passwd",
    "/%2e%2e/%2e%2e/etc/passwd",
    "/%2E%2E/%2E%2E/%2E%2E/%2E%2E/%2E%2E/%2E%2E/etc/passwd",
    "/..%2f..%2f..%2f..%2f..%2f..%2fetc%2fpasswd",
    "/%2e%2e%2f%2e%2e%2f%2e%2e%2f%2e%2e%2f%2e%2e%2f%2e%2e%2fetc%2fpasswd",
    "/%252e%252e/%252e%252e/%252e%252e/etc/passwd",
    "/..\\..\\..\\..\\..\\..\\etc\\passwd",
    "/%5c..%5c..%5c..%5c..%5c..%5c..%5cetc%5cpasswd",
    "/....//....//....//....//etc/passwd",
    "/%c0%ae%c0%ae/%c0%ae%c0%ae/%c0%ae%c0%ae/etc/passwd",
    "//etc/passwd",
    "/%2F%2Fetc%2Fpasswd",
    "/etc/passwd",
    "/./../../../../../../etc/passwd",
    "/index.html/../../../../../../etc/passwd",
    "/%00/../../../../../../etc/passwd",
    "/../../../../../../../../proc/self/environ",
    "/../../../../demo/app.py",
    "/../../../site-packages/viser/_viser.py",
    "/?/../../../../etc/passwd",
)


DEMO_APP = {"robot": "active", "preset": "stand"}  # the default host


def http_get(port: int, path: str, host: str = "127.0.0.1") -> tuple[int, bytes]:
    """(status, body) of a raw GET: the path goes out byte for byte."""
    with socket.create_connection((host, port), timeout=10) as s:
        s.sendall(
            f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n".encode()
        )
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    return int(head.split()[1]), body


def listening_addresses(port: int) -> list[str]:
    """The local addresses of the sockets listening on `port` (Linux /proc/net)."""
    found = []
    for table, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.split(":")
            if int(hex_port, 16) == port and state == "0A" and len(address) == width:
                found.append(address)
    return found


def other_addresses() -> list[str]:
    """This machine's non-loopback IPv4 addresses (maybe none in a sandbox)."""
    found = set()
    try:
        for info in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET):
            found.add(info[4][0])
    except OSError:
        pass
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("192.0.2.1", 9))  # no packet is sent; picks the outgoing interface
            found.add(s.getsockname()[0])
    except OSError:
        pass
    return sorted(a for a in found if not a.startswith("127.") and a != "0.0.0.0")


def test_the_server_listens_on_loopback_only(app):
    assert DEFAULT_HOST == "127.0.0.1" and app.host == "127.0.0.1"
    assert app.server.get_host() == "127.0.0.1"
    if Path("/proc/net/tcp").exists():
        assert listening_addresses(app.port) == ["0100007F"]  # 127.0.0.1, nothing else
    assert http_get(app.port, "/")[0] == 200
    with pytest.raises(OSError):  # another loopback address: not bound
        socket.create_connection(("127.0.0.2", app.port), timeout=2).close()
    for address in other_addresses():
        with pytest.raises(OSError):
            socket.create_connection((address, app.port), timeout=2).close()


def test_other_hosts_get_a_plain_warning():
    from dcm_stepping.demo.cli.main import build_parser

    assert build_parser().parse_args(["serve"]).host == "127.0.0.1"
    for host in LOOPBACK_HOSTS:
        assert host_warning(host, LOOPBACK_HOSTS) is None
    warning = host_warning("0.0.0.0", LOOPBACK_HOSTS)
    assert "anyone who can reach this address can control the simulation" in warning


@pytest.mark.parametrize("path", TRAVERSALS)
def test_paths_outside_the_served_assets_get_nothing(app, path):
    status, body = http_get(app.port, path)
    assert b"root:" not in body and b"PATH=" not in body and b"import " not in body
    assert status != 200 or body == INDEX_HTML, f"{path} -> {status}, {body[:80]!r}"


def test_the_page_itself_is_served(app):
    status, body = http_get(app.port, "/")
    assert status == 200 and body == INDEX_HTML
    assert http_get(app.port, "/no-such-file.js")[0] == 404


def test_no_share_link_is_ever_requested(app, monkeypatch):
    tunnels = []
    monkeypatch.setattr(
        "viser._viser.ViserTunnel", lambda *a, **k: tunnels.append(a) or pytest.fail("tunnel")
    )
    client = ViserWsClient(app.port).hello()
    try:
        theme = client.last.get("ThemeConfigurationMessage", {})
        assert theme.get("show_share_button") is False  # the page shows no share button ...
        before = app.guard.share_requests
        client.send({"type": "ShareUrlRequest"})  # ... and a request sent anyway is refused
        deadline = time.monotonic() + 10
        while app.guard.share_requests == before and time.monotonic() < deadline:
            time.sleep(0.05)
        assert app.guard.share_requests == before + 1
        time.sleep(0.3)
        assert tunnels == []
        assert "ShareUrlUpdated" not in client.last
    finally:
        client.close()


def test_a_page_from_another_site_cannot_drive_the_demo(app):
    assert app.guard.complete and app.guard.loopback
    friend = ViserWsClient(app.port, origin=f"http://127.0.0.1:{app.port}").hello()
    try:
        reset = friend.controls_snapshot()["Reset"]
        before = app.sim.latest().counters.resets
        refused = app.guard.refused_connections
        intruder = ViserWsClient(app.port, origin="http://evil.example")
        try:  # at once, racing the server's look at the handshake
            intruder.send(CAMERA)
            intruder.send_update(reset, {"value": True})
        except ConnectionClosed:
            pass  # the server was quicker
        assert intruder.closed.wait(10), "the cross-site websocket stayed open"
        assert intruder.ws.close_code == 1008 and intruder.frames == 0
        assert app.guard.refused_connections == refused + 1
        time.sleep(0.5)
        assert app.sim.latest().counters.resets == before  # its click did nothing
        intruder.close()
        friend.click("Reset")  # the page's own origin: let in
        assert app.sim.wait_for(lambda s: s.counters.resets > before, 10) is not None
    finally:
        friend.close()


@pytest.mark.parametrize(
    ("origin", "host", "loopback", "allowed"),
    [
        (None, "127.0.0.1:8080", True, True),  # a script on this machine
        ("http://127.0.0.1:8080", "127.0.0.1:8080", True, True),
        ("http://localhost:8080", "localhost:8080", True, True),
        ("http://[::1]:8080", "[::1]:8080", True, True),
        ("http://evil.example", "127.0.0.1:8080", True, False),  # another site's page
        ("http://127.0.0.1:3000", "127.0.0.1:8080", True, False),  # another local server
        ("null", "127.0.0.1:8080", True, False),  # a sandboxed frame or a file
        ("http://evil.example:8080", "evil.example:8080", True, False),  # DNS rebinding
        ("http://lab-pc:8080", "lab-pc:8080", False, True),  # --host 0.0.0.0, same page
        ("http://evil.example", "lab-pc:8080", False, False),
    ],
)
def test_which_websockets_are_let_in(origin, host, loopback, allowed):
    assert connection_allowed(origin, host, loopback)[0] is allowed


def test_gui_messages_set_values_only_and_bad_values_are_refused_on_the_page(app):
    sim = app.sim
    client = ViserWsClient(app.port).hello()
    try:
        deadline = time.monotonic() + 10
        while len(app.server.get_clients()) == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        reset = client.controls_snapshot()["Reset"]
        refused = app.guard.refused_updates
        # properties other than the value (here: the button's callbacks), unknown controls,
        # values of the wrong type or shape: never reach viser
        client.send_update(reset, {"update_cb": []})
        client.send_update(reset, {"value": True, "disabled": True})
        client.send_update("no-such-uuid", {"value": 1.0})
        client.set("DCM gain K_xi (1/s)", "3.5")
        client.set("DCM gain K_xi (1/s)", None)
        client.set("DCM gain K_xi (1/s)", True)
        client.set("DCM gain K_xi (1/s)", [1.0, 2.0])
        client.set("Robot", {"name": "passive"})
        deadline = time.monotonic() + 10
        while app.guard.refused_updates < refused + 8 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert app.guard.refused_updates == refused + 8
        # values of the right type out of range: refused by the commands, told on the page
        before = sim.latest()
        client.set("DCM gain K_xi (1/s)", 99.0)
        client.set("DCM gain K_xi (1/s)", float("nan"))
        client.set("Step duration T (s)", -1.0)
        client.set("Robot", "hermes")
        client.set("com rank", "9")
        client.set("Force (body weights)", 5.0)  # a push slider: checked on its own
        # every refusal named (the page may also hold the wrong-type note from above)
        hints = ("[0, 20]", "[0.2, 1.5]", "valid: active, bolt, passive, talos", "[1, 3]", "[0, 1]")
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            bodies = " | ".join(_refusals(client))
            if all(hint in bodies for hint in hints):
                break
            time.sleep(0.05)
        for hint in hints:
            assert hint in bodies, bodies
        after = sim.latest()
        assert after.parameters == before.parameters and after.robot == "active"
        assert after.hierarchy == before.hierarchy
        controls = page_view(app, newest=True).controls  # this client's page
        assert controls.push_fraction.value == pytest.approx(0.1)  # last good value
        # the callbacks survived: a plain click still works
        resets = sim.latest().counters.resets
        client.click("Reset")
        assert sim.wait_for(lambda s: s.counters.resets > resets, 10) is not None
        assert sim.submit(cmd.SetParameter("dcm_gain_per_s", 3.0)).accepted
    finally:
        client.close()


def _refusals(client) -> list[str]:
    return [body for title, body in client.notes() if title == "Refused"]


def test_a_garbage_frame_closes_only_its_own_connection(app):
    good = ViserWsClient(app.port).hello()
    bad = ViserWsClient(app.port)
    try:
        bad.ws.send(b"\x00\x01 not msgpack")
        assert bad.closed.wait(10)
        frames = good.frames
        resets = app.sim.latest().counters.resets
        good.click("Reset")
        assert app.sim.wait_for(lambda s: s.counters.resets > resets, 10) is not None
        time.sleep(0.5)
        assert good.frames > frames and not good.closed.is_set()
    finally:
        bad.close()
        good.close()
