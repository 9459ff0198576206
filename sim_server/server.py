"""ZeroMQ remote API server, protocol version 2: CBOR maps over ZeroMQ (docs/protocol.md,
Transport).

One ROUTER socket serves every client (REQ sockets, e.g. the official PyPI client). ROUTER lets the
server *hold* a reply (docs/protocol.md, Held replies and heartbeats): a ``sim.step`` is answered
only after its pass has run, so a stepping client costs one round trip per step and no busy
``_*wait*_`` ping-pong. While a reply is held longer than ``heartbeat_s`` the server sends
``_*wait*_`` (the client answers ``_*executed*_`` and keeps waiting), so a client with a receive
timeout can tell a slow barrier from a dead server.

Stepping (docs/protocol.md, Stepping): each client uuid has a stepping level. While any client
steps, a pass runs only once every stepping client has asked for it (a barrier). With no stepping
client a running simulation free-runs, as fast as possible or in real time. A remote stop clears
every client's stepping. A client idle past its timeout is forgotten, so it cannot freeze the
others. When a held call is done, and what it returns, is :class:`WaitForPasses`'s to decide.

Security and limits (docs/protocol.md, Security and limits): with ``curve_dir`` only clients whose
public key is in ``DIR/allowed`` get past the CURVE handshake (``sim_server.keys``); a bind other
than loopback needs CURVE or an explicit ``insecure``. Whatever the keys: at most ``max_clients``
client states (the least recently active one is forgotten for a newcomer), at most
``max_held_per_client`` held calls each, a stepping client that leaves another stepping client
waiting ``barrier_timeout_s`` without asking for a pass leaves the barrier, and a pass every stepping
client has asked for runs before the next message is read (no flood delays it).
"""
from __future__ import annotations

import ipaddress
import logging
import os
import signal
import socket as socketlib
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass

import cbor2
import zmq

from .api import ApiError, ClientState, SimApi, WaitForPasses
from .simulation import Simulation

log = logging.getLogger("sim_server")

MAX_MESSAGE_BYTES = 16 * 1024 * 1024
MAX_CLIENTS = 1000            # client states (uuids) remembered at once
MAX_HELD_PER_CLIENT = 8       # calls of one uuid waiting for passes at once
BARRIER_TIMEOUT_S = 10.0      # how long a stepping client may leave others waiting
EVICTION_SCAN = 64            # how many of the least recently active states eviction looks at
VERSION_MISMATCH = "The client ZeroMQ remote API version does not match CoppeliaSim's version"

# The message loop calls pyzmq's compiled socket methods with int flags, not its Python layer
# (send_multipart, recv_multipart, Socket.poll), which builds IntFlag enums and a new Poller on
# every call: ≈ 12 µs per request and reply on this VM, a third of the per-call budget
# (docs/protocol.md, Speed; bench/bench_protocol.py).
_send_frame, _recv_frame, _socket_option = zmq.backend.Socket.send, zmq.backend.Socket.recv, \
    zmq.backend.Socket.get
_SNDMORE, _RCVMORE, _EVENTS, _POLLIN = (int(f) for f in (zmq.SNDMORE, zmq.RCVMORE, zmq.EVENTS,
                                                         zmq.POLLIN))


def normalize_bind(bind: str) -> str:
    """``tcp://host:0`` -> ``tcp://host:*``: port 0 means "any free port" to most servers, but
    ZeroMQ spells that ``*``."""
    head, sep, port = bind.rpartition(":")
    return f"{head}:*" if sep and port == "0" else bind


class InsecureBind(ValueError):
    """Binding beyond loopback without CURVE and without ``insecure``."""


def is_local(bind: str) -> bool:
    """Can only this machine reach ``bind``? Loopback TCP (``127.x``, ``::1``, a name that
    resolves only to those), ``ipc://`` and ``inproc://``. A wildcard (``*``, ``0.0.0.0``,
    ``::``), an interface name or any other address is not."""
    scheme, _, rest = bind.partition("://")
    if scheme in ("ipc", "inproc"):
        return True
    if scheme != "tcp":
        return False
    host = rest.rpartition(":")[0].split(";")[-1].strip("[]")
    if host in ("", "*"):
        return False
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        pass
    try:
        infos = socketlib.getaddrinfo(host, None)
    except OSError:
        return False  # e.g. an interface name: ZeroMQ binds it, we cannot vouch for it
    return bool(infos) and all(ipaddress.ip_address(i[4][0].split("%")[0]).is_loopback
                               for i in infos)


def insecure_bind_message(bind: str) -> str:
    return (f"refusing to serve {bind} without authentication: it is not loopback, so anyone who "
            "can reach it could drive the simulation. Give --curve DIR (keys from 'sim-server "
            "keygen DIR'), or --insecure to accept that (the official CoppeliaSim client has no "
            "CURVE keys)")


class _Client(ClientState):
    """A :class:`ClientState` plus what only the server tracks. A change of stepping level
    (``sim.setStepping``, a remote stop, ...) keeps the server's table of stepping clients
    current, whoever makes it."""

    def __init__(self, uuid: str, desired_step: int, server: "SimServer") -> None:
        self._server: SimServer | None = None
        self._level = 0
        super().__init__(uuid=uuid, desired_step=desired_step)
        self.held_calls = 0
        self.asked_at = time.monotonic()  # last asked for a pass, or started stepping
        self._server = server

    @property  # type: ignore[override]
    def stepping_level(self) -> int:
        return self._level

    @stepping_level.setter
    def stepping_level(self, value: int) -> None:
        old, self._level = self._level, value
        if self._server is not None and (old > 0) != (value > 0):
            self._server._stepping_changed(self, value > 0)


@dataclass
class Held:
    """A reply withheld until the simulation has advanced."""

    envelope: list[bytes]
    client: ClientState
    wait: WaitForPasses
    target_pass: int
    since: float
    waiting_ack: bool = False  # a ``_*wait*_`` went out; the client's ``_*executed*_`` is due


class SimServer:
    def __init__(self, simulation: Simulation, bind: str = "tcp://127.0.0.1:23000",
                 heartbeat_s: float = 0.5, max_client_timeout_s: float | None = None,
                 max_message_bytes: int = MAX_MESSAGE_BYTES, curve_dir: str | None = None,
                 insecure: bool = False, max_clients: int = MAX_CLIENTS,
                 barrier_timeout_s: float = BARRIER_TIMEOUT_S,
                 max_held_per_client: int = MAX_HELD_PER_CLIENT) -> None:
        """``curve_dir``: serve only clients whose public key is in ``DIR/allowed``
        (``sim_server.keys``). Without it, a ``bind`` other than loopback raises
        :class:`InsecureBind` unless ``insecure``."""
        if curve_dir is None and not insecure and not is_local(bind):
            raise InsecureBind(insecure_bind_message(bind))
        self.sim = simulation
        self.clients: OrderedDict[str, _Client] = OrderedDict()  # least recently active first
        self.stepping: dict[str, _Client] = {}
        self.api = SimApi(simulation, lambda: list(self.clients.values()))
        self.heartbeat_s = heartbeat_s
        self.max_client_timeout_s = max_client_timeout_s
        self.max_message_bytes = max_message_bytes
        self.max_clients = max(1, int(max_clients))
        self.barrier_timeout_s = float(barrier_timeout_s)
        self.max_held_per_client = max(1, int(max_held_per_client))
        self.held: list[Held] = []
        self.security = "curve" if curve_dir else "none" if is_local(bind) else "insecure"
        self._auth = None
        if curve_dir:  # the ZAP handler lives in a context: give this server its own
            from .keys import CurveAuth
            self._ctx = zmq.Context()
            try:
                self._auth = CurveAuth(self._ctx, curve_dir)
            except BaseException:
                self._ctx.term()
                raise
        else:
            self._ctx = zmq.Context.instance()
        self.socket = self._ctx.socket(zmq.ROUTER)
        self.socket.setsockopt(zmq.LINGER, 0)
        try:
            if self._auth is not None:
                self._auth.apply(self.socket)
            self.socket.bind(normalize_bind(bind))
        except BaseException:
            self._close_transport()
            raise
        self.address = self.socket.getsockopt_string(zmq.LAST_ENDPOINT)
        self._stop = threading.Event()
        self._realtime_origin: tuple[float, float] | None = None
        self._stall_since: float | None = None   # when the barrier began keeping a waiter waiting
        self._last_barrier_check = 0.0
        self._limit_counts: dict[str, int] = {}  # what the limits did since the last log line
        self._limit_logged = -1e9

    # --- main loop ---------------------------------------------------------------------------
    def request_stop(self, *_: object) -> None:
        self._stop.set()

    def serve_forever(self, watch_parent: int | None = None) -> None:
        last_gc = time.monotonic()
        poll_list = [(self.socket, _POLLIN)]
        try:
            while not self._stop.is_set():
                timeout_ms = self._poll_timeout_ms()
                if zmq.zmq_poll(poll_list, timeout_ms):
                    # drain what is there before deciding on a pass; EVENTS instead of a
                    # NOBLOCK recv that raises zmq.Again: no exception on the hot path.
                    # Fair draining: once a held call's pass may run, it runs before the next
                    # message (ZeroMQ already reads the connections round-robin), so a flood
                    # delays a stepping client by one message, not by a batch.
                    for _ in range(1000):
                        self._handle(self._recv())
                        if self.held and self._pass_allowed():
                            break
                        if not _socket_option(self.socket, _EVENTS) & _POLLIN:
                            break
                if self._pass_allowed() and self._realtime_ready():
                    self._advance()
                now = time.monotonic()
                self._heartbeat(now)
                self._check_barrier(now)
                if now - last_gc > 0.5:
                    last_gc = now
                    self._forget_idle_clients(now)
                    self._log_limits(now)
                    if watch_parent is not None and os.getppid() != watch_parent:
                        log.warning("parent process %d is gone; shutting down", watch_parent)
                        break
        finally:
            self.close()

    def close(self) -> None:
        self._close_transport()
        self.sim.close()

    def _close_transport(self) -> None:
        if not self.socket.closed:
            self.socket.close(linger=0)
        if self._auth is not None:
            self._auth.close()
            self._auth = None
            self._ctx.term()

    def _poll_timeout_ms(self) -> int:
        if self._pass_allowed():
            if self.sim.realtime and self._realtime_origin is not None:
                wall0, t0 = self._realtime_origin
                return max(0, int(((wall0 + self.sim.t - t0) - time.monotonic()) * 1000))
            return 0
        return 50 if not self.held else int(self.heartbeat_s * 500)

    # --- stepping ----------------------------------------------------------------------------
    def _pass_allowed(self) -> bool:
        if not self.sim.running:
            return False
        count = self.sim.pass_count
        for c in self.stepping.values():
            if c.desired_step <= count:
                return False
        return True

    def _stepping_changed(self, client: _Client, stepping: bool) -> None:
        if stepping:
            if self.clients.get(client.uuid) is client:
                self.stepping[client.uuid] = client
                client.asked_at = time.monotonic()  # joining the barrier counts as asking
        elif self.stepping.get(client.uuid) is client:
            del self.stepping[client.uuid]

    def _check_barrier(self, now: float) -> None:
        """A stepping client that has not asked for a pass for ``barrier_timeout_s`` while
        another stepping client waits for one leaves the barrier (its stepping level drops to
        0). Checked every 50 ms. A non-stepping client waiting for a pass does not count: it
        waits for whatever pass comes, as in CoppeliaSim."""
        if now - self._last_barrier_check < 0.05:
            return
        self._last_barrier_check = now
        if not self.held or not self.stepping or self._pass_allowed() or not any(
                self.stepping.get(h.client.uuid) is h.client for h in self.held):
            self._stall_since = None
            return
        if self._stall_since is None:
            self._stall_since = now
            return
        deadline = now - self.barrier_timeout_s
        count = self.sim.pass_count
        late = [c for c in self.stepping.values() if c.desired_step <= count
                and max(self._stall_since, c.asked_at) < deadline]
        for c in late:
            c.stepping_level = 0
        if late:
            self._count("left_barrier", len(late), now)

    def _realtime_ready(self) -> bool:
        if not self.sim.realtime or self.stepping:
            self._realtime_origin = None
            return True
        now = time.monotonic()
        if self._realtime_origin is None:
            self._realtime_origin = (now, self.sim.t)
        wall0, t0 = self._realtime_origin
        return now >= wall0 + (self.sim.t - t0)

    def _advance(self) -> None:
        try:
            self.sim.run_pass()
        except Exception as exc:  # an engine failure must not kill the server
            log.exception("engine failed during a pass")
            self.sim.stop()
            self._release_all(error=f"simulation pass failed: {exc}")
            return
        self._stall_since = None
        for h in list(self.held):
            if h.wait.done(self.sim, h.target_pass):
                self._finish(h)
            elif h.client.stepping_level > 0:
                h.client.desired_step = self.sim.pass_count + 1  # ask for the next pass too

    def _hold(self, envelope: list[bytes], client: _Client, wait: WaitForPasses) -> None:
        if wait.ready_now(self.sim):
            self._reply(envelope, client, {"ret": wait.result()})
            return
        if client.held_calls >= self.max_held_per_client:
            self._reply(envelope, client, {"err": "too many calls of this client waiting for "
                                                  f"passes (limit {self.max_held_per_client})"})
            return
        now = time.monotonic()
        if client.stepping_level > 0:
            client.desired_step = self.sim.pass_count + 1
            client.asked_at = now
        client.held_calls += 1
        self.held.append(Held(envelope, client, wait, wait.target_pass(self.sim), now))

    def _unhold(self, h: Held) -> None:
        self.held.remove(h)
        h.client.held_calls -= 1

    def _finish(self, h: Held) -> None:
        self.held.remove(h)
        if h.waiting_ack:  # the client still owes us its _*executed*_; answer that one instead
            h.waiting_ack = False
            h.since = -1.0  # marks "done": reply as soon as the ack arrives
            self.held.append(h)
            return
        h.client.held_calls -= 1
        try:
            reply = {"ret": h.wait.result()}
        except Exception as exc:
            reply = {"err": f"{exc}"}
        self._reply(h.envelope, h.client, reply)

    def _release_all(self, error: str | None = None) -> None:
        """Stopped or paused: every held call returns at once (docs/protocol.md, Stopping and
        pausing)."""
        for h in list(self.held):
            if error is not None:
                self._unhold(h)
                if not h.waiting_ack:
                    self._reply(h.envelope, h.client, {"err": error})
            else:
                self._finish(h)

    def _heartbeat(self, now: float) -> None:
        for h in self.held:
            if not h.waiting_ack and h.since >= 0 and now - h.since > self.heartbeat_s:
                h.waiting_ack = True
                self._send(h.envelope, {"func": "_*wait*_", "args": []})
                h.client.last_seen = now

    def _forget_idle_clients(self, now: float) -> None:
        """Forget clients idle past their timeout. A held call keeps its client only while the
        client answers the heartbeats (an unanswered ``_*wait*_`` does not)."""
        busy = {id(h.client) for h in self.held if not h.waiting_ack}
        for uuid, c in list(self.clients.items()):
            timeout = c.timeout_s
            if self.max_client_timeout_s is not None:
                timeout = min(timeout, self.max_client_timeout_s)
            if id(c) not in busy and now - c.last_seen > timeout:
                log.debug("forgetting client %s, idle for %.1f s", uuid, now - c.last_seen)
                self._count("idle", 1, now)
                self._drop_client(uuid, None)

    _LIMIT_LOGS = {
        "idle": (logging.INFO, "forgot %d idle client(s)"),
        "evicted": (logging.WARNING, "forgot %d client(s) to make room for new ones (--max-clients)"),
        "left_barrier": (logging.WARNING, "%d stepping client(s) left the barrier: no pass asked "
                                          "for while another client waited (--barrier-timeout)"),
    }

    def _count(self, kind: str, n: int, now: float) -> None:
        """Count a limit's action; logged at once after a quiet spell, else summed over 10 s
        (a flood must not flood the log too)."""
        self._limit_counts[kind] = self._limit_counts.get(kind, 0) + n
        if now - self._limit_logged >= 10.0:
            self._log_limits(now)

    def _log_limits(self, now: float) -> None:
        if now - self._limit_logged < 10.0:
            return
        for kind, n in self._limit_counts.items():
            if n:
                level, text = self._LIMIT_LOGS[kind]
                log.log(level, text, n)
                self._limit_logged = now
        self._limit_counts.clear()

    def _drop_client(self, uuid: str, error: str | None) -> None:
        """Remove a client's state; its held calls are dropped, answered with ``error`` if
        given."""
        c = self.clients.pop(uuid, None)
        if c is None:
            return
        self.stepping.pop(uuid, None)
        c._server = None
        if c.held_calls:
            for h in [h for h in self.held if h.client is c]:
                self._unhold(h)
                if error is not None and not h.waiting_ack:
                    self._send(h.envelope, {"err": error})

    def _evict_one(self) -> None:
        """Make room for a new client: of the least recently active states, forget the first
        with no held call and no stepping, else the first with no held call, else the least
        recently active one (its held calls get an error)."""
        best, best_rank = None, 3
        for k, (uuid, c) in enumerate(self.clients.items()):
            rank = 2 if c.held_calls else 1 if c.stepping_level > 0 else 0
            if rank < best_rank:
                best, best_rank = uuid, rank
                if rank == 0:
                    break
            if k + 1 >= EVICTION_SCAN:
                break
        self._count("evicted", 1, time.monotonic())
        self._drop_client(best, f"this client was forgotten to make room for new ones "
                                f"(limit {self.max_clients} clients)")

    # --- messages ----------------------------------------------------------------------------
    def _recv(self) -> list[bytes]:
        frames = [_recv_frame(self.socket, 0)]
        while _socket_option(self.socket, _RCVMORE):
            frames.append(_recv_frame(self.socket, 0))
        return frames

    def _send(self, envelope: list[bytes], payload: dict) -> None:
        data = cbor2.dumps(payload)
        for frame in envelope:
            _send_frame(self.socket, frame, _SNDMORE)
        _send_frame(self.socket, data, 0)

    def _reply(self, envelope: list[bytes], client: ClientState | None, payload: dict) -> None:
        if client is not None:
            client.last_seen = time.monotonic()
        try:
            self._send(envelope, payload)
        except (TypeError, ValueError, cbor2.CBOREncodeError) as exc:
            self._send(envelope, {"err": f"internal error: cannot encode reply: {exc}"})

    def _handle(self, frames: list[bytes]) -> None:
        envelope, payload = frames[:-1], frames[-1]
        if len(payload) > self.max_message_bytes:
            self._reply(envelope, None, {"err": f"request too large: {len(payload)} bytes "
                                                 f"(limit {self.max_message_bytes})"})
            return
        try:
            req = cbor2.loads(payload)
        except Exception as exc:
            self._reply(envelope, None, {"err": f"cannot decode request: {exc}"})
            return
        if not isinstance(req, dict):
            self._reply(envelope, None, {"err": "malformed request: expected a CBOR map, got "
                                                 f"{type(req).__name__}"})
            return
        uuid = req.get("uuid")
        if not isinstance(uuid, str):
            self._reply(envelope, None, {"err": VERSION_MISMATCH + " (request has no uuid; "
                                                 "this server speaks protocol 2)"})
            return
        func = req.get("func")
        if not isinstance(func, str):
            self._reply(envelope, None, {"err": "malformed request: missing or non-string 'func'"})
            return
        client = self._client(uuid, req)
        if func == "_*executed*_":
            self._executed(envelope, client)
            return
        if func == "_*end*_":
            self.clients.pop(uuid, None)
            self.stepping.pop(uuid, None)
            self._send(envelope, {})
            return
        args = req.get("args", [])
        if not isinstance(args, list):
            self._reply(envelope, client, {"err": "malformed request: 'args' must be an array"})
            return
        n = req.get("argsL", len(args))
        if isinstance(n, int) and not isinstance(n, bool) and 0 <= n <= 10000:
            args = (args + [None] * n)[:n]  # Lua drops trailing nils: honour argsL (docs/protocol.md, Requests and replies)
        args = [None if a == "_*NIL*_" else a for a in args]
        try:
            result = self._dispatch(client, func, args)
        except ApiError as exc:
            self._reply(envelope, client, {"err": str(exc)})
            return
        except KeyError:
            self._reply(envelope, client, {"err": f"No such function: {func}"})
            return
        except Exception as exc:  # never leave a request unanswered
            log.exception("internal error in %s", func)
            self._reply(envelope, client, {"err": f"internal error in {func}: {exc}"})
            return
        if isinstance(result, WaitForPasses):
            self._hold(envelope, client, result)
        else:
            self._reply(envelope, client, {"ret": result})
        if func in ("sim.stopSimulation", "sim.pauseSimulation"):
            self._release_all()

    def _executed(self, envelope: list[bytes], client: ClientState) -> None:
        for h in self.held:
            if h.envelope == envelope and h.waiting_ack:
                h.waiting_ack = False
                h.since = time.monotonic()
                return
            if h.envelope == envelope and h.since < 0:  # finished while the ack was in flight
                self._unhold(h)
                self._reply(envelope, client, {"ret": h.wait.result()})
                return
        self._reply(envelope, client, {"ret": []})

    def _client(self, uuid: str, req: dict) -> _Client:
        c = self.clients.get(uuid)
        if c is None:
            if len(self.clients) >= self.max_clients:
                self._evict_one()
            c = _Client(uuid, self.sim.pass_count, self)
            timeout = req.get("timeout")
            if isinstance(timeout, (int, float)) and not isinstance(timeout, bool) and timeout > 0:
                c.timeout_s = float(timeout)
            self.clients[uuid] = c
            log.debug("new client %s (timeout %.0f s)", uuid, c.timeout_s)
        else:
            self.clients.move_to_end(uuid)
        c.last_seen = time.monotonic()
        return c

    def _dispatch(self, client: ClientState, func: str, args: list) -> list | WaitForPasses:
        if func == "zmqRemoteApi.require":
            name = args[0] if args else None
            if not isinstance(name, str):
                raise ApiError("in zmqRemoteApi.require: argument 1 is not a string.")
            if name.split("-")[0] != "sim":
                raise ApiError(f"module '{name}' not found")
            return []
        if func == "zmqRemoteApi.info":
            name = args[0] if args else None
            return [self.api.info() if name == "sim" else {}]
        if func.startswith("sim."):
            return self.api.call(client, func[4:], args)
        raise KeyError(func)


def install_signal_handlers(server: SimServer) -> None:
    signal.signal(signal.SIGINT, server.request_stop)
    signal.signal(signal.SIGTERM, server.request_stop)
