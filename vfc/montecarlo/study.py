"""The robustness study of docs/robustness.md: both controllers, each uncertainty, known and model error."""

from __future__ import annotations

from pathlib import Path

from vfc import config
from vfc.config import Config
from vfc.montecarlo.running import run
from vfc.montecarlo.sampling import VarySpec, nominal_model, sample
from vfc.montecarlo.summary import about as _about
from vfc.montecarlo.summary import summarize

STUDY = {
    "mass +-20 %": ["VEH_MASS=rel:uniform:-0.2,0.2"],
    "inertia +-30 %": ["J_SCALE=abs:uniform:0.7,1.3"],
    "tau_h down to half": ["SCN_TAU_H=rel:uniform:-0.5,0"],
    "pulse up to 2.5x": ["PULSE_SCALE=abs:uniform:1,2.5"],
}
STUDY_COMMAND = "python -m vfc.montecarlo --study docs/robustness.md"


def study(
    out: Path, n: int = 200, seed: int = 1, workers: int = 2, config_path: str = "configs/consistent.toml"
):
    """Both controllers on the same draws: each uncertainty alone and all four at once; writes Markdown."""
    import time

    base = config.load(config_path)
    cases = dict(STUDY)
    cases["all four at once"] = [s for v in STUDY.values() for s in v]
    table: dict[tuple[str, str], dict] = {}
    t0 = time.perf_counter()
    for ctl in ("nftsm", "pid"):
        # Every case of one controller in one run (large batches are the fast ones), split afterwards;
        # then the same draws with each controller built from the nominal vehicle (model error).
        b = config.with_value(base, "CTL_CONTROLLER", ctl)
        cfgs: list[Config] = []
        for texts in cases.values():
            cfgs += sample(b, [VarySpec.parse(t) for t in texts], n, seed)[0]
        for model, models in (("true", None), ("nominal", [nominal_model(c, b) for c in cfgs])):
            res = run(cfgs, None, chunk=-(-len(cfgs) // workers), workers=workers, models=models)
            for j, name in enumerate(cases):
                part = {k: v[j * n : (j + 1) * n] for k, v in res.items()}
                table[(ctl, model, name)] = summarize(part, {})
    # The nominal vehicle, both controllers: the per-axis numbers behind the pass rates.
    from vfc.batch import simulate_batch
    from vfc.batch.metrics import vehicle_dict

    nominal = {
        ctl: vehicle_dict(simulate_batch([config.with_value(base, "CTL_CONTROLLER", ctl)]).metrics, 0)
        for ctl in ("nftsm", "pid")
    }
    wall = time.perf_counter() - t0
    rows = [f"{k}:{a}" for k in ("settling_time_s", "overshoot_pct", "recovery_time_s") for a in "xyz"]
    rows.append("torque_bounded")
    lines = [
        "# Robustness of the paper's controller against a PX4-style PID baseline",
        "",
        f"Regenerate with `{STUDY_COMMAND}` (about {_about(wall)} on the 2-core machine; "
        f"{n} vehicles per case, seed {seed}, both controllers on the same draws).",
        "",
        f"Base: `{config_path}` (10 s scenario: step to (0.5, 0.8, 1.0) m, pulse at 5 s).",
        "Uncertainties, each drawn uniformly per vehicle (`vfc montecarlo --vary` specs):",
        "",
    ]
    for name, texts in STUDY.items():
        lines.append(f"- {name}: `{' '.join('--vary ' + t for t in texts)}`")
    lines += [
        "",
        "`J_SCALE` multiplies J_x, J_y, J_z by one draw; `PULSE_SCALE` multiplies every pulse component.",
        "Cells: fraction of vehicles meeting each Table 3 row (settling < 2 s, overshoot < 5 %, recovery",
        "< 0.5 s per axis; applied torque within [tau_b, tau_h]); *all rows* also requires no loss.",
        "",
        "## The two controllers",
        "",
        "- **NFTSM (paper)**: the paper's three-loop NFTSM / DOB-SMC cascade with the gains of",
        "  `configs/consistent.toml` (the paper's Table 2 with the few changes argued in",
        "  docs/paper-reproduction.md, made by hand).",
        "- **PID baseline** (`CTL_CONTROLLER = pid`, vfc/control/pid.py): PX4's cascade (position P",
        "  -> velocity PID with D on the measured acceleration -> attitude P -> body-rate PID -> J alpha),",
        "  in SI units instead of PX4's normalised thrust, feeding the *same* thrust inversion (tilt and",
        "  |u1| limits), allocation and DOB-SMC rotor-speed loop as the NFTSM cascade; integrators stop",
        "  while the inversion limits. Its `[pid]` defaults (vfc/config.py) were tuned in PX4's order on",
        "  the nominal scenario only, by `python benchmarks/tune_pid.py`: the four P gains placed together",
        "  first (rate, attitude, velocity, position: 320 combinations), then the rate PID, attitude P,",
        "  velocity PID, position P and the z loop one at a time from the inside out, twice, each sweep",
        "  flown as one batch and scored by the worst Table 3 margin (settling / 2 s, overshoot / 5 %,",
        "  recovery / 0.5 s over x, y, z). No Monte Carlo draw was looked at. Yaw (not a Table 3 row)",
        "  keeps its hand-set gains.",
        "",
        "| [pid] | value | | [pid] | value |",
        "|---|---|---|---|---|",
    ]
    pid_keys = [
        ("rate_p_rp", "rate_i_rp"),
        ("rate_d_rp", "att_p_rp"),
        ("vel_p_xy", "vel_i_xy"),
        ("vel_d_xy", "pos_p_xy"),
        ("vel_p_z", "vel_i_z"),
        ("vel_d_z", "pos_p_z"),
        ("att_p_yaw", "rate_p_yaw"),
        ("rate_i_yaw", "rate_max"),
        ("vel_max_xy", "vel_max_z"),
        ("vel_i_max", "rate_i_max"),
    ]
    for k1, k2 in pid_keys:
        lines.append(f"| {k1} | {getattr(base.pid, k1):g} | | {k2} | {getattr(base.pid, k2):g} |")
    lines += [
        "",
        "Two ways of drawing a vehicle, both in every table. *Known*: the draw changes the plant and the",
        "model each controller is built from (mass in the thrust inversion, J in the attitude laws, tau_h",
        "in the allocation's speed limit and the rotor loop's anti-windup), so the column measures how each",
        "law copes with a different vehicle it is told about. *Model error* (`vfc montecarlo --model",
        "nominal`): the same draws, each controller built from the nominal vehicle of the base config",
        "while the plant flies the drawn one, as a controller designed for Table 1 would fly a heavier",
        "vehicle with weaker motors. The pulse is an unmodelled force for both, so its case is the same",
        "either way. No sensor noise, delay or estimator: high gains cost nothing here that they would",
        "cost on a real vehicle.",
        "Each tuning was made on the nominal vehicle only, so the draws probe margins neither was tuned",
        "for: the PID's sweep maximised its worst nominal margin (y overshoot, z settling), and a row with",
        "slack at nominal (z recovery: the nominal pulse never leaves the band) got no gain for larger",
        "pulses (measured once: vel_p_z 6 -> 15 and pos_p_z 2 -> 4 bring z's recovery from a 2.5x pulse",
        "from 0.86 s to 0.30 s; x and y stay near 0.6 s, which their gains do not fix).",
        "",
        "## Nominal vehicle",
        "",
        "| metric | NFTSM (paper) | PID baseline |",
        "|---|---|---|",
    ]

    def cell(v) -> str:
        return "never" if v is None else f"{v:.3f}"

    for a in "xyz":
        for k, label in (
            ("settling_time_s", "settling, s"),
            ("overshoot_pct", "overshoot, %"),
            ("recovery_time_s", "recovery, s"),
        ):
            lines.append(f"| {a} {label} | {cell(nominal['nftsm'][a][k])} | {cell(nominal['pid'][a][k])} |")
    torque_rows = (("peak_commanded_nm", "peak commanded torque, N m"), ("saturated_time_s", "saturated, s"))
    for k, label in torque_rows:
        lines.append(
            f"| {label} | {cell(nominal['nftsm']['torque'][k])} | {cell(nominal['pid']['torque'][k])} |"
        )
    met = {c: "met" if nominal[c]["pass"] else "not met" for c in nominal}
    lines += [
        f"| Table 3 | {met['nftsm']} | {met['pid']} |",
        "",
        "Recovery 0: the pulse never takes the axis out of its 2 % band.",
        "",
    ]
    cols = [(c, m) for c in ("nftsm", "pid") for m in ("true", "nominal")]
    for name in cases:
        lines.append(f"## {name}")
        lines.append("")
        lines.append("| Table 3 row | NFTSM, known | NFTSM, model error | PID, known | PID, model error |")
        lines.append("|---|---|---|---|---|")
        for r in rows:
            cells = " | ".join(f"{table[(c, m, name)]['table3_pass_rate'][r]:.1%}" for c, m in cols)
            lines.append(f"| {r} | {cells} |")
        for key, label in (("pass_rate", "**all rows**"), ("lost_rate", "lost (diverged)")):
            cells = " | ".join(f"{table[(c, m, name)][key]:.1%}" for c, m in cols)
            lines.append(f"| {label} | {cells} |")
        lines.append("")
    out.write_text("\n".join(lines))
    return table
