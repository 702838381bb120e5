"""Serving a room: a token for every page on the network, a presenter who drives the shared robot,
viewers who only watch it (controls disabled on the page and refused by the server), and with
`sessions` a robot of their own for each viewer while there is room.

A server on the network is simulated on loopback (the app asks for tokens whatever its host),
and one test binds 127.0.0.2, a loopback address that is not a loopback *name*, as `serve
--host` on a LAN address would be.
"""

from __future__ import annotations

import logging
import socket
import threading
import time

import numpy as np
import pytest
from viser_ws import CAMERA, ViserWsClient, page_view
from websockets.exceptions import InvalidStatus

from dcm_stepping.demo.cli.serve import host_warning
from dcm_stepping.demo.web.access import (
    TOKEN_ENV,
    Access,
    Role,
    check_token,
    cookie_name,
    make_access,
)
from dcm_stepping.demo.web.app import Admission, DemoApp, admit, keeps_up
from dcm_stepping.demo.web.guard import LOOPBACK_NAMES

PRESENTER = "presenter-token-0123456789"
VIEWER = "viewer-token-0123456789abc"
VIEW_ONLY_LABELS = {"Topic", "Camera follows robot"}  # a viewer's own page, nothing shared


def http_get(port: int, path: str, cookie: str | None = None) -> tuple[int, str, bytes]:
    """(status, head, body) of a plain GET."""
    extra = f"Cookie: {cookie}\r\n" if cookie else ""
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        request = f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n{extra}"
        s.sendall((request + "Connection: close\r\n\r\n").encode())
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    return int(head.split()[1]), head.decode("latin-1"), body


def wait_until(predicate, timeout_s: float = 15.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


DEMO_APP = {"robot": "active", "preset": "stand", "access": Access(PRESENTER, VIEWER)}


# -- the token ---------------------------------------------------------------------------------
def test_a_websocket_without_the_token_is_refused(app, caplog):
    caplog.set_level(logging.INFO)  # what `serve` logs (websockets' DEBUG has request lines)
    assert app.guard.complete
    for kwargs in ({}, {"token": "wrong-token-0123456789"}, {"token": ""}, {"cookie": "x=1"}):
        with pytest.raises(InvalidStatus) as refused:
            ViserWsClient(app.port, **kwargs)
        assert refused.value.response.status_code == 403, kwargs
    assert app.views == {}
    with ViserWsClient(app.port, token=PRESENTER).hello():  # the right token: let in
        assert wait_until(lambda: len(app.views) == 1)
        assert page_view(app).who == "presenter" and not page_view(app).read_only
    server_side = [r.getMessage() for r in caplog.records if r.name != "websockets.client"]
    assert server_side and not any(PRESENTER in m or VIEWER in m for m in server_side)


def test_the_page_needs_the_token_and_hands_it_back_as_a_cookie(app):
    assert http_get(app.port, "/")[0] == 403
    assert http_get(app.port, "/?token=wrong-token-0123456789")[0] == 403
    status, head, _ = http_get(app.port, f"/?token={VIEWER}")
    assert status == 200
    cookie = f"{cookie_name(app.port)}={VIEWER}"
    assert f"Set-Cookie: {cookie}; Path=/; HttpOnly; SameSite=Strict" in head
    assert http_get(app.port, "/", cookie=cookie)[0] == 200  # the page again, by its cookie
    # the browser's websocket carries the cookie, not the page's query string
    with ViserWsClient(app.port, cookie=cookie).hello():
        assert wait_until(lambda: len(app.views) == 1)
        assert page_view(app).who == "viewer"


# -- the roles ---------------------------------------------------------------------------------
def test_a_viewer_sees_everything_disabled_and_changes_nothing(app):
    with (
        ViserWsClient(app.port, token=PRESENTER).hello() as presenter,
        ViserWsClient(app.port, token=VIEWER).hello() as viewer,
    ):
        assert wait_until(lambda: len(app.views) == 2)
        view = page_view(app, newest=True)
        assert view.read_only and view.sim is app.sim  # the shared robot
        assert wait_until(lambda: sum(viewer.disabled().values()) > 20)
        disabled = viewer.disabled()
        assert {label for label, off in disabled.items() if not off} == VIEW_ONLY_LABELS
        assert not any(presenter.disabled().values())
        assert wait_until(lambda: any(title == "Watching" for title, _ in viewer.notes()))

        before = app.sim.latest()
        refused = app.guard.refused_viewer_messages
        viewer.click("Push")
        viewer.click("Reset")
        viewer.click("A: walk, active ankles")
        viewer.set("Speed (x real time)", 0.25)
        viewer.set("Paused", True)
        viewer.set("Step length (m)", 0.3)
        viewer.set("Robot", "bolt")
        mesh = view.scene.robot.meshes[0].name
        viewer.drag(mesh, "start", (0, 0, 0.9), (0, 0, 0.9))
        viewer.drag(mesh, "end", (0, 0, 0.9), (0, -0.5, 0.9))
        assert wait_until(lambda: app.guard.refused_viewer_messages >= refused + 9)
        time.sleep(0.5)
        after = app.sim.latest()
        assert after.counters.pushes == before.counters.pushes
        assert after.counters.resets == before.counters.resets
        assert (after.speed, after.paused, after.robot) == (before.speed, before.paused, "active")
        assert after.parameters == before.parameters and after.scenario == before.scenario
        assert not np.any(after.push_force_world)
        assert not view.scene.drag_arrow.visible

        # its own page's topic is its own business
        refused = app.guard.refused_viewer_messages
        viewer.set("Topic", viewer.options["Topic"][1])
        viewer.set("Camera follows robot", False)
        assert wait_until(lambda: not view.controls.follow.value)
        assert app.guard.refused_viewer_messages == refused

        # the presenter drives
        presenter.click("Push")
        assert app.sim.wait_for(lambda s: s.counters.pushes > before.counters.pushes, 10)


def test_a_viewers_panel_refuses_even_without_the_guard(app):
    """The panel itself refuses (the second line of defence behind the websocket guard)."""
    with ViserWsClient(app.port, token=VIEWER).hello():
        assert wait_until(lambda: len(app.views) == 1)
        controls = page_view(app).controls
        assert controls.read_only and all(h.disabled for h in controls.all_inputs())
        pushes = app.sim.latest().counters.pushes
        controls.submit_push(None, 50.0, 90.0)
        time.sleep(0.3)
        assert app.sim.latest().counters.pushes == pushes


# -- each student's own robot ------------------------------------------------------------------
def test_sessions_up_to_the_cap_then_watching_and_nothing_left_behind(monkeypatch):
    from dcm_stepping.demo.web import app as app_module

    monkeypatch.setattr(app_module, "keeps_up", lambda _s: True)  # the cap alone decides here
    monkeypatch.setattr(app_module, "SETTLING_S", 0.0)  # no robot waits for another's start
    demo = DemoApp(
        port=0, robot="active", preset="stand", access=Access(PRESENTER, VIEWER), sessions=2
    )
    demo.start()
    try:
        time.sleep(0.5)
        threads = threading.active_count()
        students = [ViserWsClient(demo.port, token=VIEWER).hello() for _ in range(3)]
        assert wait_until(lambda: len(demo.views) == 3)
        views = [v for _, v in sorted(demo.views.items())]
        own = [v for v in views if v.sim is not demo.sim]
        assert len(own) == 2 and len(demo.sessions) == 2
        assert views[2].read_only and views[2].sim is demo.sim
        assert not demo.sim.held  # the third page watches it
        assert wait_until(lambda: any("taken" in body for _, body in students[2].notes()))
        assert not any(students[0].disabled().values())
        # a student drives its own robot only
        shared = demo.sim.latest().counters.pushes
        students[0].click("Push")
        assert own[0].sim.wait_for(lambda s: s.counters.pushes == 1, 10)
        time.sleep(0.3)
        assert demo.sim.latest().counters.pushes == shared
        assert own[1].sim.latest().counters.pushes == 0
        # the presenter still drives the shared robot
        with ViserWsClient(demo.port, token=PRESENTER).hello() as presenter:
            assert wait_until(lambda: len(demo.views) == 4)
            presenter.click("Push")
            assert demo.sim.wait_for(lambda s: s.counters.pushes > shared, 10)
        sims = [v.sim for v in own]
        for student in students:
            student.close()
        assert wait_until(lambda: demo.views == {} and demo.sessions == {})
        assert demo.sim.held  # no page shows the shared robot: it gives its time away
        assert wait_until(lambda: not any(s.alive for s in sims), 10)
        assert wait_until(lambda: threading.active_count() <= threads, 10), [
            t.name for t in threading.enumerate()
        ]
    finally:
        demo.stop()


def test_admission_counts_the_cap_and_real_time():
    class S:  # the fields `keeps_up` reads
        def __init__(self, rtf, speed=1.0, paused=False):
            self.real_time_factor, self.speed, self.paused = rtf, speed, paused

    assert keeps_up(S(1.0)) and keeps_up(S(0.91)) and not keeps_up(S(0.89))
    assert keeps_up(S(0.23, speed=0.25)) and not keeps_up(S(0.2, speed=0.25))
    assert keeps_up(S(0.95, speed=4.0)) and not keeps_up(S(0.8, speed=4.0))
    assert keeps_up(S(float("nan"))) and keeps_up(S(0.0, paused=True))
    assert admit(0, 2, [S(1.0)]) == Admission(True)
    assert not admit(2, 2, [S(1.0)]).own and "2" in admit(2, 2, []).notice
    starting = admit(1, 4, [S(1.0)], starting=1)
    assert not starting.own and "starting" in starting.notice
    behind = admit(0, 2, [S(1.0), S(0.5)])
    assert not behind.own and "0.50" in behind.notice


def test_a_machine_that_falls_behind_makes_new_pages_watch(monkeypatch):
    from dcm_stepping.demo.web import app as app_module

    monkeypatch.setattr(app_module, "keeps_up", lambda _s: False)
    monkeypatch.setattr(app_module, "SETTLING_S", 0.0)  # judged at once
    demo = DemoApp(port=0, preset="stand", access=Access(PRESENTER, VIEWER), sessions=4)
    demo.start()
    try:
        with ViserWsClient(demo.port, token=VIEWER).hello() as first:
            # nothing runs yet (the shared robot is held while no page shows it): a robot
            assert wait_until(lambda: len(demo.sessions) == 1)
            assert not page_view(demo).read_only
            with ViserWsClient(demo.port, token=VIEWER).hello() as second:
                assert wait_until(lambda: len(demo.views) == 2)
                assert len(demo.sessions) == 1 and page_view(demo, newest=True).read_only
                assert wait_until(lambda: any("capacity" in b for _, b in second.notes()))
            assert not any(title == "Watching" for title, _ in first.notes())
    finally:
        demo.stop()


# -- serve's choices ----------------------------------------------------------------------------
def test_tokens_are_asked_off_loopback_only_unless_given(monkeypatch):
    monkeypatch.delenv(TOKEN_ENV, raising=False)
    for host in LOOPBACK_NAMES:
        assert make_access(None, None, False, loopback=host in LOOPBACK_NAMES).open
    lan = make_access(None, None, False, loopback=False)
    assert not lan.open and lan.presenter_token != lan.viewer_token
    assert len(lan.presenter_token) >= 32 and make_access(None, None, False, False) != lan
    assert lan.role([lan.presenter_token]) is Role.PRESENTER
    assert lan.role(["nope", lan.viewer_token]) is Role.VIEWER
    assert lan.role([]) is None and lan.role(["é" * 40]) is None
    assert lan.url("http://10.0.0.5:8080", Role.VIEWER).endswith(f"/?token={lan.viewer_token}")
    monkeypatch.setenv(TOKEN_ENV, PRESENTER)
    assert make_access(None, None, False, loopback=False).presenter_token == PRESENTER
    assert make_access(None, None, False, loopback=True).presenter_token == PRESENTER
    monkeypatch.delenv(TOKEN_ENV)
    assert make_access(None, None, True, loopback=False).open  # --no-token
    with pytest.raises(ValueError, match="choose one"):
        make_access(PRESENTER, None, True, loopback=False)
    for bad in ("short", "has space" * 3, "x" * 300, "semi;colon-0123456789"):
        with pytest.raises(ValueError, match="16 to 256"):
            check_token(bad)
    with pytest.raises(ValueError, match="differ"):
        Access(PRESENTER, PRESENTER)
    assert host_warning("0.0.0.0", LOOPBACK_NAMES, token=True) is None
    assert "without a token" in host_warning("0.0.0.0", LOOPBACK_NAMES, token=False)


def test_a_server_on_another_address_asks_for_the_token():
    """127.0.0.2 is not a loopback name: served as a LAN address is, with tokens."""
    try:
        socket.create_server(("127.0.0.2", 0)).close()
    except OSError:
        pytest.skip("127.0.0.2 cannot be bound here")
    access = make_access(None, None, False, loopback="127.0.0.2" in LOOPBACK_NAMES)
    demo = DemoApp(host="127.0.0.2", port=0, robot="active", preset="stand", access=access)
    demo.start()
    try:
        assert not demo.guard.loopback and demo.guard.complete
        with pytest.raises(InvalidStatus):
            ViserWsClient(demo.port, host="127.0.0.2")
        with ViserWsClient(demo.port, host="127.0.0.2", token=access.viewer_token) as viewer:
            viewer.send(CAMERA)
            assert wait_until(lambda: len(demo.views) == 1)
            assert page_view(demo).read_only
    finally:
        demo.stop()
