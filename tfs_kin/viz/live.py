"""A live MeshCat viewer whose server process never outlives the caller.

:class:`LiveViewer` starts ``meshcat.servers.zmqserver`` (the package's own server: WebSocket + HTTP on
127.0.0.1 only) as a child process and guarantees it is stopped:

* on leaving the ``with`` block or calling :meth:`LiveViewer.close` (normal exit, exceptions, Ctrl-C);
* at interpreter exit (``atexit``) when the caller forgot to close it;
* on Linux, when the parent dies abruptly (``PR_SET_PDEATHSIG`` = SIGTERM in the child), so even a killed
  parent leaves no server behind.

Why not ``meshcat.Visualizer()`` directly: it starts the same server but only kills it at interpreter exit and
gives no handle to stop it earlier or to know its process id.
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import io
import os
import re
import signal
import subprocess
import sys
import threading
import weakref

import meshcat

from ..errors import TfsKinError

_PR_SET_PDEATHSIG = 1
_STARTUP_TIMEOUT_S = 30.0


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def _stop_process(proc: subprocess.Popen, timeout_s: float = 5.0) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    for stream in (proc.stdout, proc.stderr):
        if stream is not None:
            stream.close()


class LiveViewer:
    """A MeshCat server on 127.0.0.1 plus a connected ``meshcat.Visualizer`` (``.vis``).

    ``url`` is the page to open in a browser, ``pid`` the server's process id. Use as a context manager::

        with LiveViewer() as viewer:
            add_robot(viewer.vis, tfs)
            viewer.wait_forever()          # until Ctrl-C; the server is stopped on the way out
    """

    def __init__(self, open_browser: bool = False):
        args = [sys.executable, "-u", "-m", "meshcat.servers.zmqserver"]
        env = dict(os.environ)
        preexec = _die_with_parent if sys.platform.startswith("linux") else None
        try:
            self._proc = subprocess.Popen(
                args,
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
                stdin=subprocess.DEVNULL,
                env=env,
                start_new_session=True,  # Ctrl-C in the terminal reaches us, and we stop the server
                preexec_fn=preexec,
            )
        except OSError as exc:
            raise TfsKinError(f"cannot start the MeshCat server: {exc}") from exc
        self._finalizer = weakref.finalize(self, _stop_process, self._proc)
        atexit.register(self._finalizer)
        try:
            self.zmq_url, self.url = self._read_urls()
        except BaseException:
            self.close()
            raise
        # keep draining the server's stdout so it can never block on a full pipe
        threading.Thread(target=self._drain, daemon=True).start()
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL itself; we report it
            self.vis = meshcat.Visualizer(zmq_url=self.zmq_url)
        if open_browser:  # pragma: no cover - interactive only
            self.vis.open()

    @property
    def pid(self) -> int:
        """Process id of the MeshCat server."""
        return self._proc.pid

    @property
    def running(self) -> bool:
        """True while the server process is alive."""
        return self._proc.poll() is None

    def _read_urls(self) -> tuple[str, str]:
        found: dict[str, str] = {}
        timer = threading.Timer(_STARTUP_TIMEOUT_S, self._proc.kill)
        timer.start()
        try:
            while len(found) < 2:
                line = self._proc.stdout.readline().decode("utf-8", "replace").strip()
                if not line and self._proc.poll() is not None:
                    raise TfsKinError(f"the MeshCat server exited early (status {self._proc.returncode})")
                m = re.match(r"^(zmq_url|web_url)=(.*)$", line)
                if m:
                    found[m.group(1)] = m.group(2)
        finally:
            timer.cancel()
        for key in found:
            if "127.0.0.1" not in found[key]:
                raise TfsKinError(f"the MeshCat server did not bind to 127.0.0.1: {found[key]}")
        return found["zmq_url"], found["web_url"]

    def _drain(self) -> None:
        stream = self._proc.stdout
        try:
            while stream.read(4096):
                pass
        except (OSError, ValueError):
            pass

    def wait_forever(self, poll_s: float = 0.5) -> None:
        """Block until Ctrl-C (KeyboardInterrupt propagates) or until the server dies."""
        while self.running:
            try:
                self._proc.wait(timeout=poll_s)
            except subprocess.TimeoutExpired:
                continue

    def close(self) -> None:
        """Disconnect and stop the server (idempotent)."""
        vis = getattr(self, "vis", None)
        if vis is not None:
            sock = getattr(vis.window, "zmq_socket", None)
            if sock is not None:
                sock.close(linger=0)
            self.vis = None
        self._finalizer()
        atexit.unregister(self._finalizer)

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
