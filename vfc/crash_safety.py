"""What `vfc run` does so that a kill, a SIGTERM or a hostile link costs nothing it should keep
(docs/reliability.md): parameters persisted atomically on every accepted change and loaded at start
(`--params FILE`), a tlog of every frame flushed twice a second (`--tlog FILE`), MAVLink 2 signing
(`--signing-key FILE`), and a shutdown that disarms and closes logs and links.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vfc import config, persist
from vfc.errors import VfcError

if TYPE_CHECKING:
    from vfc.mavlink.autopilot import Autopilot, LinkTap
    from vfc.mavlink.signing import Signing
    from vfc.mavlink.tlog import Tlog
    from vfc.vehicle import Vehicle

log = logging.getLogger("vfc.crash_safety")


class ParamStore:
    """Every configuration the vehicle accepts is saved as its difference from the config file."""

    def __init__(self, path: str | Path, base: config.Config) -> None:
        self.path = Path(path)
        self.base = base
        self.saves = 0

    def load(self) -> config.Config:
        """The base config with the persisted values applied (ConfigError names the file and key)."""
        return persist.apply(self.base, persist.load(self.path))

    def diff(self, cfg: config.Config) -> dict[str, Any]:
        out = {}
        for spec in config.PARAMS:
            v = config.get_value(cfg, spec)
            if v != config.get_value(self.base, spec):
                out[spec.name] = v
        return out

    def save(self, cfg: config.Config) -> None:
        persist.save(self.path, self.diff(cfg))
        self.saves += 1


@dataclass(frozen=True, slots=True)
class SafetyOptions:
    """`vfc run`'s --params, --tlog and --signing-* (None: not asked for)."""

    params: str | None = None  # persisted parameters file (TOML)
    tlog: str | None = None  # every frame sent and received
    signing_key: str | None = None  # MAVLink 2 signing key file
    signing_allow_unsigned: tuple[str, ...] = ("HEARTBEAT", "RADIO_STATUS")
    signing_state: str | None = None  # last signing timestamp (default: the key file + .timestamp)


class RunSafety:
    """The pieces of crash safety and signing that `vfc run` wires around its vehicle and autopilot."""

    def __init__(self, opts: SafetyOptions, base: config.Config) -> None:
        self.store = ParamStore(opts.params, base) if opts.params else None
        self.cfg = self.store.load() if self.store else base
        self.tlog: Tlog | None = None
        self.signing: Signing | None = None
        if opts.tlog:
            from vfc.mavlink.tlog import Tlog

            self.tlog = Tlog(opts.tlog)
        if opts.signing_key:
            from vfc.mavlink import pymav, signing

            key = signing.read_key(opts.signing_key)
            allowed = signing.policy_ids(pymav.dialect(), list(opts.signing_allow_unsigned))
            state = opts.signing_state or f"{opts.signing_key}.timestamp"
            self.signing = signing.Signing(key, allowed, state, opts.signing_key)

    @property
    def taps(self) -> tuple[LinkTap, ...]:
        """What the Autopilot is given to see every link and frame: the tlog, signing."""
        return tuple(t for t in (self.tlog, self.signing) if t is not None)

    def persist(self, cfg: config.Config) -> None:
        """The vehicle's on_config: save every accepted configuration (--params); OSError when it cannot."""
        if self.store is not None:
            try:
                self.store.save(cfg)
            except (OSError, ValueError) as exc:  # ValueError: a value TOML cannot hold
                raise OSError(f"{self.store.path}: {exc}") from exc

    def shutdown(self, vehicle: Vehicle, ap: Autopilot) -> float:
        """Disarm, tell the links (STATUSTEXT, a last HEARTBEAT), save the signing timestamp, close the
        tlog. Returns the seconds it took. The caller closes the links and the bus afterwards."""
        t0 = time.perf_counter()
        try:
            if vehicle.armed:
                vehicle.disarm(force=True, why="vfc stopped")
            for sev, text in vehicle.drain_notices():
                ap.statustext(sev, text)
            ap.broadcast(ap.telemetry.heartbeat())
        except Exception:  # never let a failing goodbye keep the logs open
            log.exception("shutdown: telling the links failed")
        if self.signing is not None:
            self.signing.close()
        if self.tlog is not None:
            self.tlog.close()
        return time.perf_counter() - t0


def check_options(opts: SafetyOptions) -> None:
    """A file option naming a folder, or a file in a missing folder, fails before anything starts."""
    for opt in ("params", "tlog", "signing_key"):
        v = getattr(opts, opt)
        if v is not None and Path(v).is_dir():
            raise VfcError(f"--{opt.replace('_', '-')} {v}: is a folder, expected a file")
        if v is not None and opt != "signing_key" and not Path(v).resolve().parent.is_dir():
            raise VfcError(f"--{opt.replace('_', '-')} {v}: its folder {Path(v).parent} does not exist")
