"""Part 2 of the study: one measurement per PAPER-NOTES point that has a number."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from ground.study.flights import (
    CHANGES,
    JR_FIX,
    UNBOUNDED,
    bounds,
    make_cfg,
)
from ground.study.sweep import (
    _f,
)

# ----------------------------------------------------------------------------------------------------
# Part 2: PAPER-NOTES measurements


def notes_jobs(quick: bool) -> list[dict[str, Any]]:
    """Every flight the notes need, labelled 'point/what'."""
    U, B = bounds(UNBOUNDED), bounds(0.1)
    jobs: list[dict[str, Any]] = []

    def add(label, preset, over, **kw):
        jobs.append({"label": label, "preset": preset, "overrides": over, **kw})

    add("ref/consistent", "consistent", B, chatter=True)
    add("ref/paper-unbounded", "paper", U, chatter=True)
    add("1/consistent lambda=paper", "consistent", {**B, "CTL_LAMBDA": "paper"})
    add("1/paper-unbounded lambda=paper", "paper", {**U, "CTL_LAMBDA": "paper"})
    add("1/paper+jr-unbounded lambda=paper", "paper+jr", {**U, "CTL_LAMBDA": "paper"})
    add("ref/paper+jr-unbounded", "paper+jr", U)
    for r in (0.03, 0.1, 0.3, 1.0):
        add(f"3/consistent r1={r:g}", "consistent", {**B, "POS_R_X": r, "POS_R_Y": r, "POS_R_Z": r})
        add(f"3/paper+jr-unbounded r1={r:g}", "paper+jr", {**U, "POS_R_X": r, "POS_R_Y": r, "POS_R_Z": r})
    for r in (0.1, 10.0, 100.0):
        add(f"3/consistent r2={r:g}", "consistent", {**B, "ATT_R_R": r, "ATT_R_P": r, "ATT_R_Y": r})
    for xi in (0.1, 10.0):
        add(f"3/consistent xi2={xi:g}", "consistent", {**B, "ATT_XI_R": xi, "ATT_XI_P": xi, "ATT_XI_Y": xi})
    for cd in (0.0, 0.1):
        add(f"3/consistent cd={cd:g}", "consistent", {**B, "VEH_CD": cd})
    add(
        "5/consistent no limits",
        "consistent",
        {**B, "POS_TILT_MAX": 1.5, "POS_AZ_MIN": 0.1, "POS_ACC_MAX": 1000.0},
    )
    add(
        "5/paper+jr-unbounded no limits",
        "paper+jr",
        {**U, "POS_TILT_MAX": 1.5, "POS_AZ_MIN": 0.1, "POS_ACC_MAX": 1000.0},
    )
    add("6/consistent body", "consistent", {**B, "ATT_KINEMATICS": "body"})
    add("6/paper+jr-unbounded euler", "paper+jr", {**U, "ATT_KINEMATICS": "euler"})
    for wn in (10.0, 20.0, 200.0, 1000.0):
        add(f"7/consistent att_wn={wn:g}", "consistent", {**B, "CTL_ATT_WN": wn})
    for tau in (0.0001, 0.001, 0.02, 0.05):
        add(f"7/consistent rotor_tau={tau:g}", "consistent", {**B, "CTL_ROT_TAU": tau})
    add("7/consistent no feed-forward", "consistent", {**B, "CTL_FF": False})
    add("7/paper+jr-unbounded no feed-forward", "paper+jr", {**U, "CTL_FF": False})
    add("8/consistent per-rotor clip", "consistent", {**B, "CTL_ALLOC": "clip"})
    for th in (0.03, 0.05):
        add(f"8/consistent tau_h={th:g}", "consistent", bounds(th))
        add(f"8/consistent tau_h={th:g} per-rotor clip", "consistent", {**bounds(th), "CTL_ALLOC": "clip"})
    add("8/consistent omega_margin=1", "consistent", {**B, "CTL_W_MARGIN": 1.0})
    add("9/paper tau_h=0.1 observer", "paper", B, kind="observer")
    add("9/paper unbounded observer", "paper", U, kind="observer")
    add("9/paper+jr unbounded observer", "paper+jr", U, kind="observer")
    add("9/consistent observer", "consistent", B, kind="observer")
    add("9/consistent no antiwindup observer", "consistent", {**B, "CTL_ANTIWINDUP": False}, kind="observer")
    add("13/consistent blayer=0.01", "consistent", {**B, "CTL_BLAYER": 0.01}, chatter=True)
    add("13/paper-unbounded blayer=0.01", "paper", {**U, "CTL_BLAYER": 0.01}, chatter=True)
    # Ablation: paper (unbounded) plus one change; consistent (tau_h 0.1) minus one change.
    for name, over in CHANGES.items():
        add(f"A/paper-unbounded + {name}", "paper", {**U, **over})
        back = {k: getattr_default(k) for k in over}
        add(f"A/consistent - {name}", "consistent", {**B, **back})
    if quick:
        keep = ("ref/", "1/consistent", "9/paper tau", "9/consistent observer", "7/consistent no")
        jobs = [j for j in jobs if j["label"].startswith(keep)]
    return jobs


def getattr_default(name: str) -> Any:
    """The paper's value of a parameter (configs/paper.toml)."""
    from vfc import config

    spec = config.PARAMS_BY_NAME[name]
    return config.get_value(make_cfg("paper"), spec)


def analytic_notes() -> dict[str, Any]:
    """Numbers that need no flight: lambda joins, odd roots, hover, u1 at t = 0, rotor time constants,
    loop poles, mixer layout and gyroscopic sign."""
    from vfc.control.nftsm import Lambda, sig
    from vfc.control.position import PositionGains, position_law
    from vfc.plant.dynamics import PlantParams
    from vfc.plant.mixer import mix

    out: dict[str, Any] = {}
    # 1. lambda at e_s, beta = 0.5 (attitude), m/n = 3/5, e_s = 0.01
    for form in ("paper", "scaled"):
        lam = Lambda.make(0.5, 3, 5, 0.01, form)
        es, h = 0.01, 1e-12
        out[f"lambda_{form}"] = {
            "value_below": lam.value(es - h),
            "value_above": lam.value(es),
            "value_jump": lam.value(es) - lam.value(es - h),
            "slope_below": lam.slope(es - h),
            "slope_above": lam.slope(es),
            "slope_jump": lam.slope(es) - lam.slope(es - h),
            "slope_at_0": lam.slope(0.0),
        }
    # 2. odd roots
    out["odd_root"] = {"sig(-0.5, 0.6)": sig(-0.5, 0.6), "python (-0.5)**0.6": str((-0.5) ** 0.6)}
    # 11. hover
    for preset in ("paper", "consistent"):
        p = PlantParams.from_config(make_cfg(preset))
        wh = p.hover_speed()
        out[f"hover_{preset}"] = {
            "omega_h": wh,
            "thrust_per_rotor_n": p.b * wh * wh,
            "torque_nm": p.hover_torque(),
            "open_loop_tau_s": p.jr / (2 * p.km * wh + p.cv),
        }
    # 5. raw u1 at t = 0 (paper gains, no limits)
    cfg = make_cfg("paper")
    g = PositionGains.from_config(cfg)
    s = cfg.scenario
    u1, _ = position_law(
        (s.x0, s.y0, s.z0),
        (0.0, 0.0, 0.0),
        (s.x_d, s.y_d, s.z_d),
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        g.packed(),
        0,
    )
    norm = math.sqrt(sum(v * v for v in u1))
    out["u1_t0"] = {
        "u1": u1,
        "norm_over_g": norm / cfg.vehicle.gravity,
        "tilt_deg": math.degrees(math.atan2(math.hypot(u1[0], u1[1]), u1[2])),
    }
    # 9. loop poles (linear part: e'' + (alpha + gamma) e' + alpha gamma e; lambda adds its slope to alpha)
    poles = {}
    for preset in ("paper", "consistent"):
        c = make_cfg(preset)
        lam0 = Lambda.make(
            c.attitude.beta_roll, c.attitude.m, c.attitude.n, c.attitude.es, c.control.lambda_form
        ).slope(0.0)
        lamp = Lambda.make(
            c.position.beta_x, c.position.m, c.position.n, c.position.es, c.control.lambda_form
        ).slope(0.0)
        poles[preset] = {
            "rotor": sorted([c.rotor.k, c.rotor.kappa]),
            "attitude_roll_far": sorted([c.attitude.alpha_roll, c.attitude.gamma_roll]),
            "attitude_roll_near_0": sorted([c.attitude.alpha_roll + lam0, c.attitude.gamma_roll]),
            "position_x_far": sorted([c.position.alpha_x, c.position.gamma_x]),
            "position_x_near_0": sorted([c.position.alpha_x + lamp, c.position.gamma_x]),
        }
    out["poles_rad_s"] = poles
    # 12. layout from the mixer: torque of a unit increase of w_i^2
    cfgc = make_cfg("consistent")
    v = cfgc.vehicle
    layout = {}
    for i in range(4):
        w = [0.0] * 4
        w[i] = 1.0
        _, tr, tp, ty = mix(tuple(w), v.b, v.arm, v.km)
        # thrust F at r = (rx, ry, 0): torque (ry F, -rx F, 0) -> rx = -tp/(bF), ry = tr/(bF)
        rx, ry = -tp / v.b, tr / v.b
        pos = {(1, 0): "+x", (-1, 0): "-x", (0, 1): "+y", (0, -1): "-y"}[
            (round(rx / v.arm), round(ry / v.arm))
        ]
        # body yaw reaction = -spin * k_m w^2, so spin = -sign(yaw torque)
        layout[f"rotor{i + 1}"] = {"at": pos, "spin": "+z (CCW from above)" if ty < 0 else "-z (CW)"}
    out["layout"] = layout
    out["gyro_sign"] = gyro_sign_check(cfgc)
    return out


def gyro_sign_check(cfg) -> dict[str, Any]:
    """Torque-free body with spinning rotors (b = k_m = c_v = 0): which total angular momentum
    J Omega + h e3 does the plant conserve, h = +j_r(w1 + w3 - w2 - w4) (rotors 1, 3 spin +z, as the
    mixer's yaw row implies) or its opposite?"""
    from vfc.plant.dynamics import Plant, PlantParams
    from vfc.plant.state import W1, W2, W3, W4, P, Q, R, State

    p = dataclasses.replace(
        PlantParams.from_config(cfg), b=0.0, km=0.0, cv=0.0, ground=False, jr=2.3e-5, tau_h=1.0, tau_b=-1.0
    )
    w = (600.0, 300.0, 600.0, 300.0)
    plant = Plant(p, State((0.0, 0.0, 10.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (2.0, -1.0, 0.5), w))

    def mom(x, sign):
        h = sign * p.jr * (x[W1] + x[W3] - x[W2] - x[W4])
        lx, ly, lz = p.jx * x[P], p.jy * x[Q], p.jz * x[R] + h
        return math.sqrt(lx * lx + ly * ly + lz * lz)

    a0, b0 = mom(plant.x, 1.0), mom(plant.x, -1.0)
    for _ in range(500):
        plant.step((0.0, 0.0, 0.0, 0.0), 0.001)
    a1, b1 = mom(plant.x, 1.0), mom(plant.x, -1.0)
    return {"drift_rotors13_ccw": abs(a1 - a0) / a0, "drift_rotors13_cw": abs(b1 - b0) / b0}


def rotor_step_notes() -> dict[str, Any]:
    """Open-loop (torque step) and closed-loop (speed step, rotor_law) rotor responses in the Plant."""
    from vfc.control.allocation import max_rotor_speed
    from vfc.control.cascade import Gains
    from vfc.control.rotor import rotor_law
    from vfc.plant.dynamics import Plant, PlantParams
    from vfc.plant.state import W1, State

    out: dict[str, Any] = {}
    cases = [
        ("paper jr=2.3e-3", "paper", {}),
        ("paper gains, jr=2.3e-5", "paper", {"VEH_JR": JR_FIX}),
        ("consistent", "consistent", {}),
    ]
    for label, preset, over in cases:
        cfg = make_cfg(preset, {**over, **bounds(UNBOUNDED)})
        p = PlantParams.from_config(cfg)
        wh = p.hover_speed()
        init = State((0.0, 0.0, 50.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (wh,) * 4)
        dt = 0.001
        # open loop: torque +10 % of hover torque
        plant = Plant(dataclasses.replace(p, ground=False), init)
        tq = 1.1 * p.hover_torque()
        w_end = max_rotor_speed(p.km, p.cv, tq)  # the speed that torque holds
        target = wh + 0.632 * (w_end - wh)
        t63 = None
        for k in range(1, 30001):
            plant.step((tq,) * 4, dt)
            if plant.x[W1] >= target:
                t63 = k * dt
                break
        # closed loop: speed setpoint +5 rad/s, rotor law with this preset's gains, no filter
        g = Gains.from_config(cfg).rot.packed()
        plant = Plant(dataclasses.replace(p, ground=False), init)
        wd = wh + 5.0
        integ, z = 0.0, 0.0
        c63 = None
        last_out = 0.0
        for k in range(1, 10001):
            w = plant.x[W1]
            tau, integ, z = rotor_law(w, wd, 0.0, integ, z, g, 0, dt)
            plant.step((tau,) * 4, dt)
            w = plant.x[W1]
            if c63 is None and w >= wh + 0.632 * 5.0:
                c63 = k * dt
            if abs(w - wd) > 0.1:  # 2 % of the step
                last_out = k * dt
        out[label] = {"open_loop_t63_s": t63, "closed_loop_t63_s": c63, "closed_loop_settle_2pct_s": last_out}
    return out


def hover_hold_note() -> dict[str, Any]:
    """Start at the setpoint in hover (consistent): first commanded torques and drift over 10 s."""
    from vfc.sim import simulate

    cfg = make_cfg(
        "consistent",
        {
            "SCN_X0": 0.5,
            "SCN_Y0": 0.8,
            "SCN_Z0": 1.0,
            "SCN_YAW0": 0.1,
            "SCN_PULSE_FX": 0.0,
            "SCN_PULSE_FY": 0.0,
            "SCN_PULSE_FZ": 0.0,
        },
    )
    res = simulate(cfg, 10.0)
    first = res.rows[0][res.columns.index("tau_cmd1") : res.columns.index("tau_cmd4") + 1]
    drift = max(max(abs(v - t) for v in res.column(a)) for a, t in (("x", 0.5), ("y", 0.8), ("z", 1.0)))
    return {"tau_cmd_t0": list(first), "max_drift_m_10s": drift}


NOTE_FIELDS = (
    "status",
    "over_x",
    "over_y",
    "over_z",
    "settle_x",
    "settle_y",
    "settle_z",
    "rec_x",
    "rec_y",
    "rec_z",
    "peak_cmd_nm",
)


def notes_markdown(flights: list[dict[str, Any]], an: dict[str, Any]) -> str:
    L: list[str] = []
    la, ls = an["lambda_paper"], an["lambda_scaled"]
    L.append("**Point 1, lambda at e_s = 0.01 (beta = 0.5, m/n = 3/5)**\n")
    L.append("| form | lambda(e_s-) | lambda(e_s+) | jump | slope(e_s-) | slope(e_s+) | slope jump |")
    L.append("|---|---|---|---|---|---|---|")
    for name, d in (("paper", la), ("scaled", ls)):
        L.append(
            f"| {name} | {d['value_below']:.5f} | {d['value_above']:.5f} | {d['value_jump']:.2e} | "
            f"{d['slope_below']:.4f} | {d['slope_above']:.4f} | {d['slope_jump']:.2e} |"
        )
    L.append("")
    od = an["odd_root"]
    L.append(
        f"**Point 2**: sig(-0.5, 0.6) = {od['sig(-0.5, 0.6)']:.6f}; Python's (-0.5)**0.6 = "
        f"{od['python (-0.5)**0.6']} (complex).\n"
    )
    L.append("**Point 11, hover and point 10, open-loop rotor time constant j_r / (2 k_m w_h + c_v)**\n")
    L.append(
        "| preset | omega_h (rad/s) | thrust per rotor (N) | hover torque (N m) | tau_open (s, "
        "formula) | t63 open loop (s, Plant) | t63 closed loop (s) | 2 % settle closed loop (s) |"
    )
    L.append("|---|---|---|---|---|---|---|---|")
    rs = an["rotor_steps"]
    for preset, key in (
        ("paper", "paper jr=2.3e-3"),
        ("paper gains, jr 2.3e-5", "paper gains, jr=2.3e-5"),
        ("consistent", "consistent"),
    ):
        h = an["hover_paper" if preset == "paper" else "hover_consistent"]
        if preset.startswith("paper gains"):
            h = dict(h)
        r = rs[key]
        L.append(
            f"| {preset} | {h['omega_h']:.2f} | {h['thrust_per_rotor_n']:.4f} | {h['torque_nm']:.5f} |"
            f" {h['open_loop_tau_s']:.4f} | {_f(r['open_loop_t63_s'], 3)} | "
            f"{_f(r['closed_loop_t63_s'], 3)} | {_f(r['closed_loop_settle_2pct_s'], 3)} |"
        )
    L.append("")
    hh = an["hover_hold"]
    L.append(
        f"Hover hold (consistent, started at the setpoint, no pulse): first commanded torques "
        f"{', '.join(f'{v:.5f}' for v in hh['tau_cmd_t0'])} N m; largest drift in 10 s "
        f"{hh['max_drift_m_10s']:.2e} m.\n"
    )
    u = an["u1_t0"]
    L.append(
        f"**Point 5**: the paper's position law at t = 0 asks u1 = ({u['u1'][0]:.2f}, {u['u1'][1]:.2f}, "
        f"{u['u1'][2]:.2f}) m/s^2, |u1| = {u['norm_over_g']:.2f} g at a tilt of "
        f"{u['tilt_deg']:.1f} deg.\n"
    )
    L.append(
        "**Point 9, linear loop poles (rad/s)**: rotor s = e + kappa int e with s' = -k s gives "
        "poles k, kappa; the NFTSM loops give alpha (plus lambda's slope near e = 0) and gamma.\n"
    )
    L.append(
        "| preset | rotor | attitude (large e) | attitude (e near 0) | position (large e) | "
        "position (e near 0) |"
    )
    L.append("|---|---|---|---|---|---|")
    for preset, p in an["poles_rad_s"].items():
        L.append(
            f"| {preset} | "
            + " | ".join(
                ", ".join(f"{v:.3g}" for v in p[k])
                for k in (
                    "rotor",
                    "attitude_roll_far",
                    "attitude_roll_near_0",
                    "position_x_far",
                    "position_x_near_0",
                )
            )
            + " |"
        )
    L.append("")
    L.append(
        "**Point 12, layout from the mixer and the gyroscopic sign**: "
        + "; ".join(f"{k} at {v['at']}, spin {v['spin']}" for k, v in an["layout"].items())
        + f". Torque-free body with spinning rotors, relative drift of |J Omega + h e3| over 0.5 s: "
        f"{an['gyro_sign']['drift_rotors13_ccw']:.1e} with h = j_r(w1 + w3 - w2 - w4) (rotors 1, 3 "
        f"spin +z, as the yaw row says), {an['gyro_sign']['drift_rotors13_cw']:.1e} with the opposite "
        f"sign.\n"
    )
    # Flights
    L.append(
        "**Flights for the notes** (7 s, pulse 1.304 N on x, y, z at 5 s; `B` = tau_h 0.1 N m, "
        "tau_b 0; `U` = unbounded). Overshoot in %, times in s, `-` = never reached.\n"
    )
    L.append(
        "| point / flight | status | overshoot x/y/z | settle x/y/z | recovery x/y/z | peak cmd (N m) |"
        " extra |"
    )
    L.append("|---|---|---|---|---|---|---|")
    for r in flights:
        extra = []
        if "reversals_per_s" in r:
            extra.append(
                f"chatter: {r['reversals_per_s']:.0f} reversals/s, rms dtau {r['dtau_rms_nm']:.1e} N m"
            )
        if "dg_over_D_share" in r:
            extra.append(
                f"|dGamma| > D {100 * r['dg_over_D_share']:.0f} % of ticks, max "
                f"{r['dg_max_rads2']:.3g} rad/s^2 (D = {r['D_rads2']:g}); sgn(sigma) flips "
                f"{r['sigma_flips_per_s']:.0f}/s, longest run {r['sigma_longest_run_s']:.2f} s; "
                f"gyro peak {r['gyro_peak_nm']:.2e} N m vs cmd roll/pitch peak "
                f"{r['cmd_roll_pitch_peak_nm']:.2e}, rotors' {r['rotor_roll_pitch_peak_nm']:.2e}"
            )
        if "note" in r:
            extra.append(r["note"])
        if r["status"] == "skipped":
            L.append(f"| {r['label']} | skipped | | | | | {'; '.join(extra)} |")
            continue
        L.append(
            f"| {r['label']} | {r['status']} | "
            + "/".join(_f(r[f"over_{a}"], 1) for a in "xyz")
            + " | "
            + "/".join(_f(r[f"settle_{a}"]) for a in "xyz")
            + " | "
            + "/".join(_f(r[f"rec_{a}"]) for a in "xyz")
            + " | "
            + f"{_f(r['peak_cmd_nm'], 3)} | {'; '.join(extra)} |"
        )
    return "\n".join(L) + "\n"
