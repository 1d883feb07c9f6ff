"""The ground side of the Zenoh bus: find alive vehicles, read their state, send setpoints, actions and
disturbances (to one vehicle or, with sysid '*', to every vehicle at once), get and set parameters.

Keys and payloads are vfc.bus.schema's (world ENU, SI). Open it as a context manager: the session is
always closed on exit (an open Zenoh session can hang interpreter exit).
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from vfc.bus import schema
from vfc.bus.zenoh_backend import BusConfig, open_session


class BusError(Exception):
    """A bus request failed (no reply, a refusal); the message is one line for the user."""


@dataclass(slots=True)
class StateCache:
    """The latest state record of every vehicle heard, and how many arrived (filled from Zenoh threads)."""

    latest: dict[int, schema.StateRecord] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)
    decode_errors: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock)

    def snapshot(self) -> dict[int, schema.StateRecord]:
        with self.lock:
            return dict(self.latest)


class GroundBus:
    """A Zenoh session for ground tools; `namespace` must match the vehicles'."""

    def __init__(self, cfg: BusConfig) -> None:
        self.cfg = cfg
        self.prefix = cfg.prefix
        self._session: Any = None
        self._subs: list[Any] = []
        self.callback_errors: list[str] = []

    def __enter__(self) -> GroundBus:
        self._session = open_session(self.cfg)
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def close(self) -> None:
        s, self._session = self._session, None
        if s is None:
            return
        for sub in self._subs:
            sub.undeclare()
        self._subs = []
        s.close()

    def key(self, sysid: int | str, rest: str) -> str:
        return f"{self.prefix}vfc/{sysid}/{rest}"

    # ---- discovery ----------------------------------------------------------------------------------
    def alive(self, timeout_s: float = 2.0) -> list[int]:
        """Sysids whose liveliness token `vfc/<sysid>/alive` is declared now, sorted."""
        out = set()
        for reply in self._session.liveliness().get(self.key("*", "alive"), timeout=timeout_s):
            if reply.ok is not None:
                out.add(int(str(reply.ok.key_expr).split("/")[-2]))
        return sorted(out)

    def watch_alive(self, on_change: Callable[[int, bool], None]) -> None:
        """Call on_change(sysid, alive) for every token now present and every later appearance or loss."""
        import zenoh

        def cb(sample: Any) -> None:
            try:
                sysid = int(str(sample.key_expr).split("/")[-2])
                on_change(sysid, sample.kind == zenoh.SampleKind.PUT)
            except Exception as exc:  # collected, never lost
                self.callback_errors.append(repr(exc))

        self._subs.append(
            self._session.liveliness().declare_subscriber(self.key("*", "alive"), cb, history=True)
        )

    def info(self, sysid: int, timeout_s: float = 2.0) -> dict[str, Any]:
        return self._get_json(self.key(sysid, "info"), None, timeout_s)

    # ---- state --------------------------------------------------------------------------------------
    def subscribe_state(
        self, sysid: int | str = "*", on_record: Callable[[schema.StateRecord], None] | None = None
    ) -> StateCache:
        """Keep the latest record per vehicle (and call on_record on each, from a Zenoh thread)."""
        cache = StateCache()

        def cb(sample: Any) -> None:
            try:
                rec = schema.decode_state(sample.payload.to_bytes())
            except ValueError:
                cache.decode_errors += 1
                return
            try:
                with cache.lock:
                    cache.latest[rec.sysid] = rec
                    cache.counts[rec.sysid] = cache.counts.get(rec.sysid, 0) + 1
                if on_record is not None:
                    on_record(rec)
            except Exception as exc:
                self.callback_errors.append(repr(exc))

        self._subs.append(self._session.declare_subscriber(self.key(sysid, "state"), cb))
        return cache

    def subscribe_json(self, sysid: int | str, what: str, on_msg: Callable[[str, dict], None]) -> None:
        """Events or telemetry: on_msg(key, obj) for each message on `vfc/<sysid>/<what>`."""

        def cb(sample: Any) -> None:
            try:
                on_msg(str(sample.key_expr), json.loads(sample.payload.to_bytes()))
            except Exception as exc:
                self.callback_errors.append(repr(exc))

        self._subs.append(self._session.declare_subscriber(self.key(sysid, what), cb))

    # ---- commands -----------------------------------------------------------------------------------
    def setpoint(self, sysid: int | str, sp: schema.SetpointCommand) -> None:
        self._session.put(self.key(sysid, "cmd/setpoint"), schema.encode_setpoint(sp))

    def action(self, sysid: int | str, action: str) -> None:
        if action not in schema.ACTIONS:
            raise BusError(f"action {action!r}: allowed {', '.join(schema.ACTIONS)}")
        self._session.put(self.key(sysid, "cmd/action"), json.dumps({"action": action}).encode())

    def disturb(self, sysid: int | str, kind: str, fields: dict[str, float]) -> None:
        """A disturbance of `kind` with [scenario] keys (checked here first, so a typo fails loudly)."""
        try:
            schema.decode_disturb(kind, json.dumps(fields))
        except schema.BadCommand as exc:
            raise BusError(str(exc)) from None
        self._session.put(self.key(sysid, f"cmd/disturb/{kind}"), json.dumps(fields).encode())

    # ---- parameters ---------------------------------------------------------------------------------
    def param_get(self, sysid: int, name: str, timeout_s: float = 2.0) -> Any:
        return self._get_json(self.key(sysid, f"param/{name}"), None, timeout_s)["value"]

    def param_set(self, sysid: int, name: str, value: Any, timeout_s: float = 2.0) -> Any:
        """Set one parameter; returns the value now in force, raises BusError if refused."""
        reply = self._get_json(self.key(sysid, f"param/{name}"), json.dumps(value).encode(), timeout_s)
        return reply["value"]

    def params(self, sysid: int, timeout_s: float = 3.0) -> dict[str, Any]:
        out = {}
        for reply in self._session.get(self.key(sysid, "param/*"), timeout=timeout_s):
            if reply.ok is not None:
                obj = json.loads(reply.ok.payload.to_bytes())
                out[obj["name"]] = obj["value"]
        return out

    def _get_json(self, key: str, payload: bytes | None, timeout_s: float) -> dict[str, Any]:
        replies = list(self._session.get(key, payload=payload, timeout=timeout_s))
        for reply in replies:
            if reply.ok is not None:
                return json.loads(reply.ok.payload.to_bytes())
        for reply in replies:
            if reply.err is not None:
                try:
                    text = json.loads(reply.err.payload.to_bytes())["error"]
                except (ValueError, KeyError, TypeError):
                    text = reply.err.payload.to_string()
                raise BusError(f"{key}: {text}")
        raise BusError(f"{key}: no reply within {timeout_s:g} s")


def wait_for(cond: Callable[[], Any], timeout_s: float, what: str, period_s: float = 0.01) -> Any:
    """Poll cond() until it returns a true value; raise TimeoutError(what) after timeout_s wall seconds."""
    deadline = time.monotonic() + timeout_s
    while True:
        v = cond()
        if v:
            return v
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(period_s)


def formation_offsets(n: int, shape: str, spacing_m: float) -> list[tuple[float, float]]:
    """ENU (x, y) offsets of n vehicles: 'line' along x east, 'circle' of radius spacing, 'grid' rows."""
    if shape == "line":
        return [((i - (n - 1) / 2) * spacing_m, 0.0) for i in range(n)]
    if shape == "circle":
        return [
            (spacing_m * math.cos(2 * math.pi * i / n), spacing_m * math.sin(2 * math.pi * i / n))
            for i in range(n)
        ]
    if shape == "grid":
        cols = math.ceil(math.sqrt(n))
        return [((i % cols) * spacing_m, (i // cols) * spacing_m) for i in range(n)]
    raise BusError(f"formation {shape!r}: allowed line, circle, grid")
