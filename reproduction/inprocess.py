"""The same env, with the server's API called in-process instead of over ZeroMQ.

Used only to measure what the wire costs (``make bench``): the env code, the ``sim.*`` functions
and the engine are the very ones the server runs; only the transport is gone. One client, so a
``sim.step`` simply runs its passes at once.
"""
from __future__ import annotations

import types
from typing import Any

from client.envs.cart_table import CartTableEnv
from sim_server.api import ClientState, SimApi, WaitForPasses
from sim_server.simulation import Simulation


class LocalRemote:
    """Duck-types ``client.remote_api.RemoteApiClient`` (``require``, ``call``, ``close``)."""

    def __init__(self, scene: str = "cart_table", engine: str = "reference", dt: float = 0.01) -> None:
        self.simulation = Simulation(engine, scene, dt=dt)
        self.client = ClientState(uuid="in-process")
        self.api = SimApi(self.simulation, lambda: [self.client])

    def call(self, func: str, args: Any = ()) -> Any:
        ret = self.api.call(self.client, func.split(".", 1)[1], list(args))
        if isinstance(ret, WaitForPasses):
            sim = self.simulation
            if sim.running:
                if ret.until_time is not None:
                    while sim.t < ret.until_time - 1e-12:
                        sim.run_pass()
                else:
                    for _ in range(max(1, ret.passes)):
                        sim.run_pass()
                        if ret.until is not None and ret.until():
                            break
            ret = list(ret.after()) if ret.after is not None else []
        return None if not ret else ret[0] if len(ret) == 1 else tuple(ret)

    def require(self, name: str = "sim") -> types.SimpleNamespace:
        ns = types.SimpleNamespace()
        for key, value in self.api.info().items():
            if "func" in value:
                setattr(ns, key, lambda *a, _k=key: self.call("sim." + _k, a))
            else:
                setattr(ns, key, value["const"])
        return ns

    def close(self) -> None:
        self.simulation.close()


def make_inprocess_cart_table_env(task: int, engine: str = "reference",
                                  max_episode_steps: int | None = None) -> CartTableEnv:
    return CartTableEnv(task=task, engine=engine, max_episode_steps=max_episode_steps,
                        remote=LocalRemote("cart_table", engine))
