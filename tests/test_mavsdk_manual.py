"""MAVSDK-Python's examples/manual_control.py, message for message, by MAVSDK 4's native binding against
a `vfc run` process over loopback UDP (the harness of tests/test_mavsdk_examples.py: the example's
sleeps are spans of the vehicle's own time).

The example: one centred input (0, 0, 0.5, 0), arm, takeoff, 5 s, one more centred input,
start_position_control(), then forever a random one of its nine test inputs every 0.1 s. (It passes
[roll, pitch, throttle, yaw] to set_manual_control_input(x, y, z, r), whose x is pitch and y roll: the
order is the example's.) Its single inputs go stale after COM_RC_LOSS_T in Takeoff, so the vehicle holds
(PX4's manual control loss failsafe, COM_FAIL_ACT_T) until start_position_control() comes 5 s later,
within the Hold delay: as on PX4, the example then flies Position mode.
"""

from __future__ import annotations

import random

import pytest
from mavsdk.plugins.action import Action
from mavsdk.plugins.manual_control import ManualControl
from mavsdk.plugins.telemetry import FlightMode, LandedState, Telemetry
from test_mavsdk import Watch
from test_mavsdk_examples import _healthy, run  # noqa: F401  (run: the `vfc run` fixture)

MANUAL_INPUTS = [  # the example's test set: [roll, pitch, throttle, yaw]
    [0, 0, 0.5, 0],
    [-1, 0, 0.5, 0],
    [1, 0, 0.5, 0],
    [0, -1, 0.5, 0],
    [0, 1, 0.5, 0],
    [0, 0, 0.5, -1],
    [0, 0, 0.5, 1],
    [0, 0, 1, 0],
    [0, 0, 0, 0],
]
INPUTS = 100  # the example loops forever: 10 s of its 10 Hz inputs


@pytest.mark.parametrize("run", [1.0], indirect=True)
def test_manual_control_example_flies_position_mode(run):  # noqa: F811
    system = run.connect()
    tel, action, manual = Telemetry(system), Action(system), ManualControl(system)
    watch = Watch(tel)
    _healthy(watch)
    manual.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
    action.arm()
    action.takeoff()
    run.sleep(5.0)
    flew = watch.last["landed_state"] is LandedState.IN_AIR
    held = watch.last["flight_mode"] is FlightMode.HOLD  # the stale single input: failsafe, Hold
    manual.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
    manual.start_position_control()  # COMMAND_DENIED before manual modes existed
    assert flew and held
    rng = random.Random(15)
    modes = []
    for i in range(INPUTS):
        roll, pitch, throttle, yaw = (float(v) for v in rng.choice(MANUAL_INPUTS))
        manual.set_manual_control_input(roll, pitch, throttle, yaw)
        run.sleep(0.1)
        if i >= 15:  # HEARTBEAT (1 Hz) has told MAVSDK the mode by now
            modes.append(watch.last["flight_mode"])
    assert set(modes) == {FlightMode.POSCTL}, modes
    for _ in range(20):  # the loop goes on: its "no movement" input for 2 s
        manual.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
        run.sleep(0.1)
    t = watch.last
    assert t["flight_mode"] is FlightMode.POSCTL and t["armed"]
    assert t["landed_state"] is LandedState.IN_AIR
