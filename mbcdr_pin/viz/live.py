r"""``mbcdr view``: the live meshcat viewer on 127.0.0.1, playing a saved result.

A meshcat server bound to 127.0.0.1 only, and the result played in real time, looped,
until Ctrl-C. The server (meshcat's ZMQ/websocket bridge) runs in a thread of this
process, not as meshcat's usual subprocess, whose web server would listen on every
interface.
"""

from __future__ import annotations

import contextlib
import io
import threading
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

with warnings.catch_warnings():  # meshcat imports pyzmq's deprecated zmq.eventloop.ioloop
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import umsgpack

from ..exceptions import MbcdrError
from ..model.robot import CableRobot
from ..sim.result import Result
from .scene import PlaybackScene, robot_for_result

__all__ = ["LOCALHOST", "LiveViewer", "ViewerError", "play_live", "serve"]

LOCALHOST = "127.0.0.1"
#: The web port tried first when none is given (meshcat's usual one).
DEFAULT_PORT = 7000


class ViewerError(MbcdrError):
    """The live viewer cannot start (for example, its port is taken)."""


def _bridge_class() -> type:
    """meshcat's ZMQ/websocket bridge, bound to 127.0.0.1 only (meshcat's own server
    listens on every interface), keeping only the latest value of each property."""
    import zmq
    from meshcat.servers.tree import find_node
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LocalBridge(ZMQWebSocketBridge):  # type: ignore[misc]
        def __init__(self, *, port: int) -> None:
            self.http_servers: list[Any] = []
            try:
                # the OS assigns the ZMQ port ("*"): no probing of ports, so no race
                # between choosing a port and binding it
                super().__init__(zmq_url=f"tcp://{LOCALHOST}:*", host=LOCALHOST, port=port)
            except BaseException:
                for server in self.http_servers:
                    server.stop()
                stream = getattr(self, "zmq_stream", None)
                if stream is not None:  # unregisters its socket from the event loop
                    stream.close(linger=0)
                sock = getattr(self, "zmq_socket", None)
                if sock is not None and not sock.closed:
                    sock.close(linger=0)
                raise
            # the ports actually bound (port 0 asks the OS for a free one)
            self.zmq_url = self.zmq_socket.getsockopt_string(zmq.LAST_ENDPOINT)
            bound = [sock.getsockname()[1] for server in self.http_servers
                     for sock in server._sockets.values()]
            self.fileserver_port = int(bound[0])
            self.web_url = f"http://{LOCALHOST}:{self.fileserver_port}/static/"

        def make_app(self) -> Any:
            app = super().make_app()
            listen = app.listen

            def listen_locally(port: int, address: str | None = None, **kw: Any) -> Any:
                server = listen(port, address=LOCALHOST, **kw)
                self.http_servers.append(server)
                return server

            app.listen = listen_locally
            return app

        def handle_zmq(self, frames: list[bytes]) -> None:
            super().handle_zmq(frames)
            if len(frames) == 3 and frames[0] == b"set_property":
                # meshcat appends every set_property to the node; keep the latest per key
                path = [p for p in frames[1].decode("utf-8").split("/") if p]
                node = find_node(self.tree, path)
                seen: set[str] = set()
                kept = []
                for data in reversed(node.properties):
                    key = umsgpack.unpackb(data).get("property", "")
                    if key not in seen:
                        seen.add(key)
                        kept.append(data)
                node.properties = kept[::-1]

    return LocalBridge


class LiveViewer:
    """A meshcat server on 127.0.0.1 in a background thread, and a client to it.

    Use it as a context manager; :meth:`close` stops the server (sockets closed, thread
    joined). ``port`` is the web port, used exactly (a taken port is an error); ``None``
    takes :data:`DEFAULT_PORT` if it is free, else one the OS assigns. Ports are never
    probed: each is bound directly and the URL is read back from the bound socket.
    """

    def __init__(self, port: int | None = None) -> None:
        import asyncio

        self._ready = threading.Event()
        self._error: BaseException | None = None
        self.bridge: Any = None

        def run() -> None:
            loop = asyncio.new_event_loop()
            asyncio.set_event_loop(loop)
            try:
                bridge = _bridge_class()
                if port is not None:
                    self.bridge = bridge(port=port)
                else:
                    try:
                        self.bridge = bridge(port=DEFAULT_PORT)
                    except OSError:
                        self.bridge = bridge(port=0)
            except BaseException as exc:  # noqa: BLE001 - reported to the caller
                self._error = exc
                self._ready.set()
                loop.close()
                return
            self._ready.set()
            try:
                self.bridge.run()
            finally:
                for server in self.bridge.http_servers:
                    server.stop()
                self.bridge.zmq_stream.close()
                self.bridge.zmq_socket.close(linger=0)
                loop.run_until_complete(loop.shutdown_asyncgens())
                loop.close()

        self._thread = threading.Thread(target=run, name="meshcat-server", daemon=True)
        self._thread.start()
        if not self._ready.wait(20.0):
            raise ViewerError("the meshcat server did not start within 20 s")
        if self._error is not None:
            self._thread.join(10.0)  # the failed server's thread is gone before we report
            if isinstance(self._error, OSError):
                raise ViewerError(f"cannot listen on {LOCALHOST}:{port}: "
                                  f"{self._error.strerror or self._error}; choose another "
                                  "port, or none to take the next free one") from self._error
            raise ViewerError(f"the meshcat server failed: {self._error}") from self._error
        bridge: Any = self.bridge
        self.web_url = bridge.web_url
        self.zmq_url = bridge.zmq_url
        self.port = int(bridge.fileserver_port)
        self.vis = _client(self.zmq_url)

    def listening(self) -> list[tuple[str, int]]:
        """The (address, port) of every listening web socket."""
        out = []
        for server in self.bridge.http_servers:
            for sock in server._sockets.values():
                out.append(sock.getsockname()[:2])
        return out

    def close(self) -> None:
        if self.bridge is not None and self._thread.is_alive():
            self.bridge.ioloop.add_callback(self.bridge.ioloop.stop)
            self._thread.join(10.0)
        try:
            self.vis.window.zmq_socket.close(linger=0)
        except AttributeError:
            pass

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _client(zmq_url: str) -> meshcat.Visualizer:
    """A meshcat Visualizer on the server at ``zmq_url`` (its URL printout silenced)."""
    with contextlib.redirect_stdout(io.StringIO()):
        return meshcat.Visualizer(zmq_url=zmq_url)


def _frames_forever(n: int, loop: bool) -> Iterator[int]:
    while True:
        yield from range(n)
        if not loop:
            return


def play_live(scene: PlaybackScene, *, loop: bool = True,
              stop: threading.Event | None = None) -> None:
    """Play the scene in real time on its live Visualizer (one pass, or looped)."""
    F = scene.frames.n_frames
    period = 1.0 / scene.fps
    last_rgb = scene.cable_rgb(0).copy()
    start = time.perf_counter()
    for count, k in enumerate(_frames_forever(F, loop)):
        if stop is not None and stop.is_set():
            return
        if k == 0:
            start = time.perf_counter() - count * period
        rgb = scene.cable_rgb(k)
        changed = np.any(np.abs(rgb - last_rgb) > 1.0 / 255.0, axis=1) | (k == 0)
        last_rgb[changed] = rgb[changed]
        scene.show(k, colors=changed)
        delay = start + (count + 1) * period - time.perf_counter()
        if delay > 0:
            time.sleep(delay)


def serve(result_path: str | Path, *, port: int | None = None, loop: bool = True,
          robot: CableRobot | None = None) -> None:
    """``mbcdr view``: serve the live meshcat viewer on 127.0.0.1 and play a result.

    Prints the URL (and the run's faults and supervisor states, if any), plays the motion
    in real time (looped when ``loop``, otherwise once and then holds the last frame;
    a broken cable drawn as in the static playback) until Ctrl-C, then stops the server
    and returns.

    Raises:
        ResultError: the result file is missing or corrupt.
        ViewerError: the port is taken (``port=None`` takes the next free one instead).
    """
    result = Result.load(result_path)
    robot = robot_for_result(result) if robot is None else robot
    with LiveViewer(port) as live:
        scene = PlaybackScene(live.vis, robot, result)
        scene.build()
        print(f"mbcdr view: open {live.web_url} in a browser (Ctrl-C to stop)", flush=True)
        for line in scene.marks.lines():  # meshcat's page has no legend: the faults here
            print(f"mbcdr view: {line}", flush=True)
        try:
            play_live(scene, loop=loop)
            while True:
                time.sleep(0.5)
        except KeyboardInterrupt:
            print("mbcdr view: stopped", flush=True)
