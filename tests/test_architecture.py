"""The seams docs/architecture.md describes hold: no import cycle, one PX4 mode table both sides use, the
configuration's choices parsed into Enums with their PARAM index unchanged, and the one builder applies
persisted parameters and says goodbye the way `vfc run` does."""

from __future__ import annotations

import ast
from pathlib import Path

from ground import mav as gmav
from vfc import config, persist
from vfc.choices import ControllerKind, FenceAction
from vfc.crash_safety import SafetyOptions
from vfc.flight_types import Mode
from vfc.mavlink import convert
from vfc.mavlink.params import from_wire, wire_value
from vfc.runtime.build import RunOptions, build
from vfc.runtime.clock import LockstepClock

ROOT = Path(__file__).resolve().parents[1]


def _module(path: Path) -> str:
    return ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")


def _imports() -> dict[str, set[str]]:
    """Module -> the vfc/ground modules it imports at module level (what runs at import time)."""
    files = [*ROOT.joinpath("vfc").rglob("*.py"), *ROOT.joinpath("ground").rglob("*.py")]
    known = {_module(f) for f in files}
    graph: dict[str, set[str]] = {}
    for f in files:
        out: set[str] = set()
        for node in ast.parse(f.read_text()).body:
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                out |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
            elif isinstance(node, ast.Import):
                out |= {a.name for a in node.names}
        graph[_module(f)] = out & known
    return graph


def test_no_import_cycle_in_vfc_or_ground():
    graph = _imports()
    assert "ground.procedures" in graph["ground.demo"] and "ground.demo" in graph["ground.commands"]
    state: dict[str, int] = {}  # 1: on the path, 2: done

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for n in sorted(graph.get(m, ())):
            assert state.get(n) != 1, " -> ".join([*path, m, n])
            if n not in state:
                visit(n, [*path, m])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [])


def test_one_px4_mode_table_for_vfc_and_ground():
    assert gmav.PX4_MODES is convert.PX4_MODES
    for name in convert.PX4_MODES:
        assert gmav.mode_name(gmav.custom_mode(name)) == name
    for mode in Mode:  # what vfc sends is what ground reads, and back (DO_SET_MODE never selects ORBIT)
        word = convert.px4_custom_mode(mode)
        assert gmav.mode_name(word) == mode.name
        back = convert.mode_from_px4((word >> 16) & 0xFF, (word >> 24) & 0xFF)
        assert (back is mode) is (mode not in convert.COMMAND_ONLY)
    assert convert.mode_from_px4(*convert.PX4_MODES["MANUAL"]) is None  # a PX4 mode vfc does not fly
    assert convert.mode_from_px4(3, 1) is Mode.POSCTL  # PX4's Commander: POSCTL sub 1 (ORBIT) is Position


def test_choices_are_enums_from_load_and_their_wire_value_is_the_index():
    cfg = config.load(ROOT / "configs" / "consistent.toml")
    assert cfg.control.controller is ControllerKind.NFTSM
    cfg = config.with_value(cfg, "GF_ACTION", "rtl")
    assert cfg.flight.fence_act is FenceAction.RTL
    for spec in (p for p in config.PARAMS if p.choices):
        assert spec.enum is not None and spec.choices == tuple(e.value for e in spec.enum)
        for i, member in enumerate(spec.enum):
            raw, ptype = wire_value(spec, member)
            assert (convert.float_as_int(raw), ptype) == (i, convert.PARAM_INT32)
            assert from_wire(spec, raw, ptype) is member


def test_the_builder_applies_persisted_parameters_and_disarms_on_close(tmp_path):
    path = tmp_path / "params.toml"
    path.write_text(persist.render({"CTL_CONTROLLER": "pid", "MIS_TAKEOFF_ALT": 4.0}))
    base = config.load(ROOT / "configs" / "consistent.toml")
    running = build(base, RunOptions(safety=SafetyOptions(params=str(path))), LockstepClock())
    v = running.vehicle
    assert v.cfg.control.controller is ControllerKind.PID and v.cfg.flight.takeoff_alt == 4.0
    running.start()
    try:
        assert v.arm().ok and v.takeoff(None).ok
        running.loop.run(round(2.0 / v.dt))
        assert v.armed and v.plant.x[2] > 0.5  # flying, on the PID controller the file chose
    finally:
        running.close()
    assert not v.armed  # `vfc run`'s goodbye: disarmed before the links close


def test_every_mode_is_one_flight_mode_object_and_one_wire_line():
    from vfc.vehicle.flight_modes import MODE_TYPES, build_modes

    assert sorted(m.name for m in build_modes()) == sorted(m.name for m in Mode)
    assert len({cls.mode for cls in MODE_TYPES}) == len(MODE_TYPES)  # no mode twice
    assert sorted(e.mode.name for e in convert.VFC_MODES) == sorted(m.name for m in Mode)
