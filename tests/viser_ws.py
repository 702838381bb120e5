"""A minimal viser client for tests: what a page sends over the websocket, without a browser.

It speaks viser's wire format (msgpack messages in, zstd-compressed msgpack batches out),
learns the GUI's uuids from the messages that build the panel, as the page does, and records
the notifications it is shown. It sends whatever it is told to, in or out of a control's range.
"""

from __future__ import annotations

import threading
import time

import msgspec
import viser
import zstandard
from websockets.sync.client import connect

CAMERA = {
    "type": "ViewerCameraMessage",
    "wxyz": (1.0, 0.0, 0.0, 0.0),
    "position": (3.0, -2.0, 1.2),
    "fov": 1.0,
    "near": 0.01,
    "far": 100.0,
    "image_height": 480,
    "image_width": 640,
    "look_at": (0.0, 0.0, 0.5),
    "up_direction": (0.0, 0.0, 1.0),
}


def decode_batch(raw: bytes) -> list[dict]:
    """The messages of one server -> client websocket frame."""
    n_inner = int.from_bytes(raw[:8], "little")
    n_compressed = int.from_bytes(raw[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(
        raw[16 : 16 + n_compressed], max_output_size=n_inner
    )
    return msgspec.msgpack.decode(inner)["messages"]


class ViserWsClient:
    """One page's websocket. `hello` sends the camera message after which viser counts it as a
    connected client (its GUI callbacks run only then)."""

    def __init__(
        self,
        port: int,
        origin: str | None = None,
        host: str = "127.0.0.1",
        token: str | None = None,
        cookie: str | None = None,
    ) -> None:
        """`token`: sent as `?token=` on the websocket URL; `cookie`: a `Cookie` header."""
        self.ws = connect(
            f"ws://{host}:{port}" + (f"/?token={token}" if token is not None else ""),
            subprotocols=[f"viser-v{viser.__version__}"],
            origin=origin,
            max_size=None,
            open_timeout=10,
            additional_headers={"Cookie": cookie} if cookie is not None else None,
        )
        self.controls: dict[str, str] = {}  # label -> uuid (inputs and buttons)
        self.options: dict[str, tuple] = {}  # label -> dropdown options
        self.kinds: dict[str, str] = {}  # label -> message type ("GuiSliderMessage", ...)
        self.ranges: dict[str, tuple[float, float]] = {}  # label -> slider (min, max)
        self.notifications: list[tuple[str, str]] = []  # (title, body)
        self.frames = 0
        self.last: dict[str, dict] = {}  # message type -> the last message of that type
        self.owners: dict[str, str] = {}  # scene node -> its owner ("": shared, else a page's)
        self.props: dict[str, dict] = {}  # control uuid -> its properties, updates merged
        self.closed = threading.Event()
        self._lock = threading.Lock()
        self._reader = threading.Thread(target=self._read, name="ws-test-client", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        try:
            while True:
                raw = self.ws.recv()
                messages = decode_batch(raw)
                with self._lock:
                    self.frames += 1
                    for m in messages:
                        self._note(m)
        except Exception:
            self.closed.set()

    def _note(self, m: dict) -> None:
        kind = m.get("type", "")
        self.last[kind] = m
        if isinstance(m.get("name"), str) and isinstance(m.get("owner"), str):
            self.owners[m["name"]] = m["owner"]
        props = m.get("props")
        if kind == "GuiUpdateMessage" and m.get("uuid") in self.props:
            self.props[m["uuid"]].update(m.get("updates") or {})
        if kind.startswith("Gui") and kind.endswith("Message") and isinstance(props, dict):
            label = props.get("label")
            if label and kind not in ("GuiFolderMessage", "GuiTabGroupMessage"):
                self.controls.setdefault(label, m["uuid"])
                self.props.setdefault(m["uuid"], dict(props))
                self.kinds.setdefault(label, kind)
                if "min" in props and "max" in props:
                    self.ranges[label] = (props["min"], props["max"])
                if "options" in props:
                    self.options[label] = tuple(props["options"])
        elif kind == "NotificationShowMessage":
            self.notifications.append((m["props"]["title"], m["props"]["body"]))

    # -- sending ----------------------------------------------------------------------------
    def send(self, message: dict) -> None:
        self.ws.send(msgspec.msgpack.encode(message))

    def hello(self, timeout_s: float = 20.0) -> ViserWsClient:
        """Send the camera, then wait until the panel has arrived."""
        self.send(CAMERA)
        deadline = time.monotonic() + timeout_s
        while "Push" not in self.controls_snapshot() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert "Push" in self.controls_snapshot(), "the GUI did not arrive"
        return self

    def disabled(self) -> dict[str, bool]:
        """label -> whether the page shows that control disabled."""
        with self._lock:
            return {
                label: bool(self.props.get(uuid, {}).get("disabled"))
                for label, uuid in self.controls.items()
            }

    def controls_snapshot(self) -> dict[str, str]:
        with self._lock:
            return dict(self.controls)

    def notes(self) -> list[tuple[str, str]]:
        with self._lock:
            return list(self.notifications)

    def uuid_of(self, label: str, timeout_s: float = 10.0) -> str:
        """The uuid of control `label`, waiting for it: the panel streams in control by control,
        so "Push" having arrived (hello) does not mean every control has."""
        deadline = time.monotonic() + timeout_s
        while label not in self.controls_snapshot() and time.monotonic() < deadline:
            time.sleep(0.05)
        return self.controls_snapshot()[label]

    def set(self, label: str, value) -> None:
        """What the page sends when control `label` changes (any value, in range or not)."""
        self.send_update(self.uuid_of(label), {"value": value})

    def click(self, label: str) -> None:
        self.set(label, True)

    def send_update(self, uuid, updates) -> None:
        self.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": updates})

    def drag(self, node: str, phase: str, start, end) -> None:
        self.send(
            {
                "type": "SceneNodeDragMessage",
                "phase": phase,
                "name": node,
                "instance_index": None,
                "start_position": tuple(start),
                "start_screen_pos": (320.0, 240.0),
                "end_position": tuple(end),
                "end_screen_pos": (300.0, 240.0),
                "button": "left",
                "modifier": None,
                "owner": self.owners.get(node, ""),  # echoed, as the page does
            }
        )

    def close(self) -> None:
        self.ws.close()
        self._reader.join(5.0)

    def __enter__(self) -> ViserWsClient:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()


def page_view(app, newest: bool = False, timeout_s: float = 20.0):
    """The `ClientView` of the app's oldest (or newest) page, once its robot is drawn."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        views = sorted(app.views.items())
        if views:
            view = views[-1 if newest else 0][1]
            if view.scene.robot is not None:
                return view
        time.sleep(0.05)
    raise AssertionError("no page view with its robot drawn")
