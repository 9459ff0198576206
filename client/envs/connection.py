"""How every env reaches its scene: a given server, an embedded one, or an in-process bridge."""
from __future__ import annotations

from typing import Any

from ..remote_api import RemoteApiClient
from ..server_process import SimServerProcess


class SceneConnection:
    """The ``sim`` namespace of a server holding ``scene``, and what must be closed with it.

    ``remote``: an already connected client object (``require('sim')``, ``close()``), e.g. the
    in-process bridge; else ``address`` (``tcp://host:port``); else a server process is started
    with ``engine`` and stopped on :meth:`close`. A server holding another scene loads ``scene``.
    """

    def __init__(self, scene: str, address: str | None = None, engine: str = "pybullet",
                 timeout_s: float = 5.0, remote: Any | None = None) -> None:
        self.server: SimServerProcess | None = None
        if remote is None:
            if address is None:
                self.server = SimServerProcess(scene=scene, engine=engine)
                address = self.server.address
            remote = RemoteApiClient(address, timeout_s=timeout_s)
        self.address = address or "in-process"
        self.remote = remote
        self.sim = remote.require("sim")
        if self.sim.getStringParam(self.sim.stringparam_scene_name) != scene:
            self.sim.stopSimulation()
            self.sim.loadScene(scene)

    def close(self) -> None:
        """Stop the simulation (if the server is still there), disconnect, stop our server."""
        try:
            if self.remote is not None:
                try:
                    self.sim.stopSimulation()
                except Exception:
                    pass  # the server may be gone already; closing must not fail
                self.remote.close()
        finally:
            self.remote = None
            if self.server is not None:
                self.server.close()
                self.server = None
