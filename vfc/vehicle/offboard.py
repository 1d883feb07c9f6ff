"""OFFBOARD: setpoint checks and freshness (COM_OF_LOSS_T), and the reference each setpoint becomes —
shaped (NAV_SP_SHAPE: the pure law of vfc.control.reference) or raw (the paper's step); an attitude or
body-rate target (SET_ATTITUDE_TARGET) becomes the controller's att_sp, the position loop skipped."""

from __future__ import annotations

import dataclasses
import math

from vfc.control.reference import approach, clamp_motion, ramp_velocity
from vfc.control.setpoint import AttitudeSetpoint, RateSetpoint, Setpoint
from vfc.flight_types import (
    ACCEPTED,
    MAX_ACC_MPS2,
    MAX_BODY_RATE_RADS,
    MAX_POS_M,
    MAX_THRUST_N,
    MAX_VEL_MPS,
    MAX_YAW_RAD,
    MAX_YAW_RATE_RADS,
    AttitudeTarget,
    Landed,
    Mode,
    Motors,
    OffboardTarget,
    Reply,
    Severity,
)
from vfc.numeric import finite, wrap_pi
from vfc.plant.state import RATE, VX, VY, VZ, YAW, X, Y, Z
from vfc.scenario import Scenario
from vfc.vehicle.base import Vec3, VehicleBase, deny
from vfc.vehicle.disturbances import Pulse
from vfc.vehicle.navigator import BELOW_GROUND_M, EPS

# As PX4 (offboardCheck.cpp): one setpoint younger than COM_OF_LOSS_T makes OFFBOARD available; MAVSDK's
# Offboard.start() sends one setpoint and DO_SET_MODE at once, so a warm-up here refuses it.
OFFBOARD_WARMUP_S = 0.0
# An offboard position setpoint that comes with a velocity and lies this close to the reference (a
# trajectory streamed with its feed-forward) is followed as sent; a farther one is approached, shaped.
TRACK_JUMP_M = 0.25
TRACK_JUMP_MPS = 0.5
OUTSIDE_FENCE = "Setpoint ignored: outside the geofence"
NOTICE_EVERY_S = 1.0  # a repeated refusal is told at most this often
_ZERO: Vec3 = (0.0, 0.0, 0.0)


def _refusal(sp: OffboardTarget | AttitudeTarget) -> str:
    """Why a setpoint is ignored whole ("" when it is not): non-finite or out-of-range fields."""
    if isinstance(sp, AttitudeTarget):
        return _attitude_refusal(sp)
    vals: list[float] = []
    for v in (sp.pos_enu_m, sp.vel_enu_mps, sp.acc_enu_mps2):
        if v is not None:
            vals.extend(v)
    for v in (sp.yaw_rad, sp.yaw_rate_rads):
        if v is not None:
            vals.append(v)
    if not finite(*vals):
        return "Setpoint ignored: non-finite field"
    if (
        (sp.pos_enu_m is not None and max(map(abs, sp.pos_enu_m)) > MAX_POS_M)
        or (sp.vel_enu_mps is not None and max(map(abs, sp.vel_enu_mps)) > MAX_VEL_MPS)
        or (sp.acc_enu_mps2 is not None and max(map(abs, sp.acc_enu_mps2)) > MAX_ACC_MPS2)
        or (sp.yaw_rad is not None and abs(sp.yaw_rad) > MAX_YAW_RAD)
        or (sp.yaw_rate_rads is not None and abs(sp.yaw_rate_rads) > MAX_YAW_RATE_RADS)
    ):
        return "Setpoint ignored: field out of range"
    return ""


def _attitude_refusal(sp: AttitudeTarget) -> str:
    """_refusal of an attitude or body-rate target."""
    rates = [r for r in sp.rate_body_rads or () if r is not None]
    if not finite(sp.thrust_n, *(sp.euler_rad or ()), *rates):
        return "Setpoint ignored: non-finite field"
    if (sp.euler_rad is None) == (sp.rate_body_rads is None):
        return "Setpoint ignored: neither attitude nor body rates"
    if (
        not 0.0 <= sp.thrust_n <= MAX_THRUST_N
        or max(map(abs, sp.euler_rad or (0.0,))) > MAX_YAW_RAD
        or max(map(abs, rates or [0.0])) > MAX_BODY_RATE_RADS
    ):
        return "Setpoint ignored: field out of range"
    return ""


def _kind(ob: OffboardTarget | AttitudeTarget | None) -> str:
    """What a target drives: the attitude loop, the position loop with a position, or without one."""
    if isinstance(ob, AttitudeTarget):
        return "attitude"
    return "position" if ob is not None and ob.pos_enu_m is not None else "motion"


class Offboard(VehicleBase):
    """Offboard setpoints taken, and followed in OFFBOARD mode."""

    def offboard_setpoint(self, sp: OffboardTarget | AttitudeTarget) -> Reply:
        """Take an offboard setpoint; ignored whole if a field is non-finite, absurd or outside the fence.
        A body rate left out is the one measured now (PX4's rate controller latches it so)."""
        text = _refusal(sp)
        if isinstance(sp, AttitudeTarget):
            if sp.rate_body_rads is not None and None in sp.rate_body_rads:
                now = self.plant.x[RATE]
                rates = tuple(now[i] if r is None else r for i, r in enumerate(sp.rate_body_rads))
                sp = dataclasses.replace(sp, rate_body_rads=rates)  # type: ignore[arg-type]
        elif not text and sp.pos_enu_m is not None and not self._inside(sp.pos_enu_m):
            text = OUTSIDE_FENCE
        if text:
            self._notice(Severity.WARNING, text, throttle_s=NOTICE_EVERY_S)
            return deny(text)
        t = self.t
        if t - self._ob_t > self.cfg.flight.offboard_loss_t:
            self._ob_since = t
        self._ob_t = t
        self._ob_fresh = True
        if self._scenario:
            self._scenario = False  # a client took over from the config's scenario
        if self.mode is Mode.OFFBOARD and self._ob is not None and _kind(sp) != _kind(self._ob):
            x = self.plant.x
            self._ref = [x[X], x[Y], x[Z]]
            self._ref_vel = [0.0, 0.0, 0.0]
            self._ref_acc = _ZERO
            self._ob_vel = [x[VX], x[VY], x[VZ]]
        self._ob = sp
        return ACCEPTED

    def offboard_ready(self) -> bool:
        t = self.t
        return (
            self._ob is not None
            and t - self._ob_t <= self.cfg.flight.offboard_loss_t
            and t - self._ob_since >= OFFBOARD_WARMUP_S - EPS
        )

    def _offboard_attitude(self, ob: AttitudeTarget) -> None:
        """An attitude target as the controller's att_sp, roll and pitch each within POS_TILT_MAX (the
        paper's Euler-angle attitude loop is singular at 90 degrees of pitch; PX4 flies any attitude), or a
        body-rate target as a RateSetpoint; sp holds the vehicle where it is for a later position setpoint."""
        if ob.euler_rad is not None:
            lim = self.cfg.position.tilt_max
            roll, pitch, yaw = ob.euler_rad
            roll, pitch = max(-lim, min(lim, roll)), max(-lim, min(lim, pitch))
            self.att_sp = AttitudeSetpoint((roll, pitch, yaw), ob.thrust_n)
        elif ob.rate_body_rads is not None:
            p, q, r = ob.rate_body_rads
            self.att_sp = RateSetpoint((p or 0.0, q or 0.0, r or 0.0), ob.thrust_n)
        x = self.plant.x
        self.sp = Setpoint((x[X], x[Y], x[Z]), x[YAW])

    def _offboard_sp(self, dtn: float) -> None:
        ob = self._ob
        if ob is None or isinstance(ob, AttitudeTarget):
            return
        if self._scenario and not self.cfg.scenario.shape:
            return  # the paper's raw step, set once by fly_scenario
        if ob.yaw_rad is not None:
            self._yaw_ref = ob.yaw_rad
        elif ob.yaw_rate_rads is not None:
            self._yaw_ref = wrap_pi(self._yaw_ref + ob.yaw_rate_rads * dtn)
        if self.cfg.flight.sp_shape or self._scenario:  # SCN_SHAPE: the scenario's step, shaped
            self._offboard_shaped(ob, dtn)
        else:
            self._offboard_raw(ob, dtn)

    def _offboard_shaped(self, ob: OffboardTarget, dtn: float) -> None:
        """NAV_SP_SHAPE: a position goal (extrapolated along its own velocity and acceleration between
        messages) approached by the shaped offset; a velocity or acceleration ramped within the limits."""
        f = self.cfg.flight
        lim = self._limits(f.xy_vel_max)
        r, v = self._ref, self._ref_vel
        zero = _ZERO
        if self.motors is not Motors.FLY:  # on the ground: the reference starts at the vehicle
            x = self.plant.x
            self._ref, self._ref_vel, self._ref_acc = [x[X], x[Y], x[Z]], [0.0, 0.0, 0.0], zero
            self._ob_fresh = True
            self.sp = Setpoint((x[X], x[Y], x[Z]), self._yaw_ref)
            return
        if ob.pos_enu_m is not None:
            vg, ag = clamp_motion(ob.vel_enu_mps or zero, ob.acc_enu_mps2 or zero, lim)
            tau = min(self.t - self._ob_t, f.offboard_loss_t)
            p = ob.pos_enu_m
            goal = tuple(p[i] + (vg[i] + 0.5 * ag[i] * tau) * tau for i in range(3))
            vgt = tuple(vg[i] + ag[i] * tau for i in range(3))
            if self._ob_fresh:  # the reference stays where it is; the offset takes the jump
                off = (r[0] - goal[0], r[1] - goal[1], r[2] - goal[2])
                offv = (v[0] - vgt[0], v[1] - vgt[1], v[2] - vgt[2])
                if (
                    ob.vel_enu_mps is not None
                    and math.hypot(*off) < TRACK_JUMP_M
                    and math.hypot(*offv) < TRACK_JUMP_MPS
                ):  # a trajectory streamed with its feed-forward: followed as sent
                    off, offv, offa = zero, zero, zero
                else:
                    a = self._ref_acc
                    offa = (a[0] - ag[0], a[1] - ag[1], a[2] - ag[2])
                self._off, self._off_v, self._off_a = off, offv, offa
                self._ob_fresh = False
            off, offv, offa = approach(self._off, self._off_v, self._off_a, lim, dtn)
            if self._lifting():  # the horizontal reference waits at the vehicle until it is airborne
                off = (r[0] - goal[0], r[1] - goal[1], off[2])
                offv, offa = (-vgt[0], -vgt[1], offv[2]), (-ag[0], -ag[1], offa[2])
            self._off, self._off_v, self._off_a = off, offv, offa
            ref = (goal[0] + off[0], goal[1] + off[1], goal[2] + off[2])
            vel = (vgt[0] + offv[0], vgt[1] + offv[1], vgt[2] + offv[2])
            acc = (ag[0] + offa[0], ag[1] + offa[1], ag[2] + offa[2])
        else:
            if ob.vel_enu_mps is not None:
                want = ob.vel_enu_mps
            else:
                a = ob.acc_enu_mps2 or zero
                want = (v[0] + a[0] * dtn, v[1] + a[1] * dtn, v[2] + a[2] * dtn)
            if self._lifting():
                want = (0.0, 0.0, want[2])
            vel, acc = ramp_velocity((v[0], v[1], v[2]), self._ref_acc, want, lim, dtn)
            ref = (r[0] + vel[0] * dtn, r[1] + vel[1] * dtn, max(r[2] + vel[2] * dtn, BELOW_GROUND_M))
            if not self._inside(ref):
                ref, vel, acc = (r[0], r[1], r[2]), zero, zero
                self._notice(Severity.WARNING, OUTSIDE_FENCE, throttle_s=NOTICE_EVERY_S)
        self._ref = [ref[0], ref[1], ref[2]]
        self._ref_vel = [vel[0], vel[1], vel[2]]
        self._ref_acc = acc
        self.sp = Setpoint(ref, self._yaw_ref, vel, acc)

    def _lifting(self) -> bool:
        """On the ground or not yet clear of it (land detector): no horizontal motion is asked yet."""
        return self.motors is not Motors.FLY or self.landed in (Landed.ON_GROUND, Landed.TAKEOFF)

    def _offboard_raw(self, ob: OffboardTarget, dtn: float) -> None:
        """NAV_SP_SHAPE off: the setpoint as sent (the paper's raw step)."""
        r = self._ref
        if ob.pos_enu_m is not None:
            self.sp = Setpoint(ob.pos_enu_m, self._yaw_ref, ob.vel_enu_mps or _ZERO, ob.acc_enu_mps2 or _ZERO)
            r[0], r[1], r[2] = ob.pos_enu_m
            return
        acc = ob.acc_enu_mps2 or _ZERO
        if ob.vel_enu_mps is not None:
            vel = ob.vel_enu_mps
        else:
            v = self._ob_vel
            for i in range(3):
                v[i] += acc[i] * dtn
            vel = (v[0], v[1], v[2])
        nxt = (r[0] + vel[0] * dtn, r[1] + vel[1] * dtn, max(r[2] + vel[2] * dtn, BELOW_GROUND_M))
        if self._inside(nxt):
            r[0], r[1], r[2] = nxt
        else:
            vel = _ZERO
            self._notice(Severity.WARNING, OUTSIDE_FENCE, throttle_s=NOTICE_EVERY_S)
        self.sp = Setpoint((r[0], r[1], r[2]), self._yaw_ref, vel, acc)

    def fly_scenario(self) -> None:
        """Fly the config's scenario as `vfc sim` does: armed, OFFBOARD on its setpoint, its pulse."""
        s = self.cfg.scenario
        self._scenario = True
        self.armed = True
        self.mode = Mode.OFFBOARD
        self.sp = Setpoint((s.x_d, s.y_d, s.z_d), s.yaw_d)
        self._ob = OffboardTarget((s.x_d, s.y_d, s.z_d), yaw_rad=s.yaw_d)
        if s.pulse_duration > 0.0:
            self._add_pulse(Pulse.of_scenario(Scenario.from_config(self.cfg)))
        self._start_flying()
        self._status = None
