"""The composition root and the only argparse of `vfc`: sim, params, run, swarm, router, montecarlo. Each
subcommand turns its arguments into frozen values (a Config, vfc.runtime.build.RunOptions) and passes them
in; `vfc run` builds its live vehicle with vfc.runtime.build."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from vfc.cliparse import check_non_negative, check_positive, check_speed, out_dir
from vfc.errors import VfcError

if TYPE_CHECKING:
    from vfc.runtime.build import RunOptions


def _sim(args: argparse.Namespace) -> int:
    from vfc import config, strictjson
    from vfc.metrics import flight_metrics, verdict
    from vfc.sim import simulate

    check_positive("--duration", args.duration, "seconds")
    cfg = config.load(args.config)
    if args.duration is not None and args.duration > 1e6:
        raise VfcError(f"--duration {args.duration:g}: at most 1e6 s")
    out = out_dir("--out", args.out)
    t0 = time.perf_counter()
    result = simulate(cfg, args.duration)
    result.write_csv(out / "telemetry.csv")
    wall = time.perf_counter() - t0
    cols = {name: result.column(name) for name in result.columns}
    s = cfg.scenario
    metrics = flight_metrics(cols, s.pulse_time, s.tau_h, s.tau_b, s.pulse_time + s.pulse_duration)
    metrics["config"] = cfg.source
    metrics["nonfinite_ticks"] = result.nonfinite_ticks
    metrics["diverged_at_s"] = result.lost_at_s
    if result.lost_at_s is not None:
        metrics["pass"] = False
    sim_s = result.rows[-1][0] if result.rows else 0.0
    metrics["verdict"] = verdict(metrics, s.pulse_time, sim_s, s.pulse_time + s.pulse_duration)
    (out / "metrics.json").write_text(strictjson.dumps(metrics))
    print(
        f"vfc sim: {sim_s:.3f} s simulated in {wall:.3f} s (real-time factor {sim_s / wall:.1f}); "
        f"{metrics['verdict']}; wrote {out}/telemetry.csv, metrics.json"
    )
    if not args.no_plots:
        from vfc.report import report_markdown, write_plots

        try:
            plots = write_plots(result, metrics, out, cfg)
        except ImportError:
            plots = []
            print(
                "vfc sim: matplotlib is not installed (extra 'plot'): report without plots", file=sys.stderr
            )
        pulse = (s.pulse_time, s.pulse_time + s.pulse_duration)
        (out / "report.md").write_text(report_markdown(metrics, cfg.source, plots, pulse, sim_s))
        print(f"vfc sim: wrote {out}/report.md" + (f" and {len(plots)} plots" if plots else ""))
    return 0


def _params(args: argparse.Namespace) -> int:
    from vfc import config

    if args.markdown:
        sys.stdout.write(config.parameters_doc())
    else:
        for p in config.PARAMS:
            print(f"{p.name:16s} {p.section}.{p.key} = {p.default!r} ({p.allowed()})")
    return 0


def _run_options(args: argparse.Namespace) -> RunOptions:
    """`vfc run`'s arguments as frozen run options, every one checked (addresses resolved, files'
    folders there) before anything opens."""
    from vfc.bus.options import bus_config, given
    from vfc.crash_safety import SafetyOptions, check_options
    from vfc.mavlink.links import check_url
    from vfc.runtime.build import RunOptions

    check_speed(args.speed)
    check_non_negative("--duration", args.duration, "seconds")
    check_positive("--zenoh-state-rate", args.zenoh_state_rate, "Hz")
    urls = tuple(u for u in (args.gcs, args.api, *args.link) if u and u != "none")
    for u in urls:  # every address checked (and resolved) before any link opens
        check_url(u)
    safety = SafetyOptions(args.params, args.tlog, args.signing_key,
                           tuple(args.signing_allow_unsigned.split(",")), args.signing_state)  # fmt: skip
    check_options(safety)
    bus = bus_config(args) if given(args) else None  # Zenoh (docs/bus.md): no session without --zenoh-*
    return RunOptions(urls, args.sysid, args.scenario, safety, bus)


def _run(args: argparse.Namespace) -> int:
    import logging
    import signal

    from vfc import config
    from vfc.runtime.build import build
    from vfc.runtime.clock import make_clock

    logging.basicConfig(
        level=getattr(logging, args.log.upper()), format="vfc: %(message)s", stream=sys.stderr
    )
    opts = _run_options(args)
    running = build(config.load(args.config), opts, make_clock(args.speed))  # --params applied
    loop, cfg = running.loop, running.vehicle.cfg
    running.start()
    urls = opts.urls
    print(
        f"vfc run: sysid {args.sysid}, speed {args.speed}, links: {', '.join(urls) or 'none'}",
        file=sys.stderr,
    )
    stopping: list[int] = []

    def _stop(signum: int, _frame: object) -> None:
        stopping.append(signum)
        loop.stop()

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _stop)
    try:
        if not stopping:  # a signal during start-up must not be forgotten by loop.run
            loop.run(None if args.duration is None else round(args.duration / cfg.sim.dt))
    finally:
        t_stop = time.perf_counter()
        running.close()  # disarm, last STATUSTEXT/HEARTBEAT, signing state, tlog; links, bus
        if stopping:
            took = (time.perf_counter() - t_stop) * 1e3
            print(
                f"vfc run: signal {stopping[0]}: disarmed, closed logs, links, bus in {took:.0f} ms",
                file=sys.stderr,
            )
        print(f"vfc run: {loop.stats.line()}", file=sys.stderr)
    return 0


def _montecarlo(args: argparse.Namespace) -> int:
    from vfc import config
    from vfc.montecarlo import VarySpec, main_run

    cfg = config.load(args.config)
    if args.controller:
        cfg = config.with_value(cfg, "CTL_CONTROLLER", args.controller)
    if args.shape:
        cfg = config.with_value(cfg, "SCN_SHAPE", True)
    if args.n < 1:
        raise VfcError(f"--n {args.n}: must be at least 1")
    check_positive("--duration", args.duration, "seconds")
    if args.chunk < 1 or args.workers < 1:
        raise VfcError("--chunk and --workers must be at least 1")
    if args.local_cluster < 0:
        raise VfcError(f"--local-cluster {args.local_cluster}: a number of workers, 0 (none) or more")
    specs = [VarySpec.parse(v) for v in args.vary]
    pair = tuple(args.map.split(",")) if args.map else None
    if pair is not None and len(pair) != 2:
        raise VfcError(f"--map {args.map!r}: expected two names, A,B")
    if pair is not None and not set(pair) <= {s.name for s in specs}:
        raise VfcError(f"--map {args.map}: both names must be --vary names (varied: "
                       f"{', '.join(s.name for s in specs) or 'none'})")  # fmt: skip
    out_dir("--out", args.out)
    client = cluster = None
    if args.scheduler or args.local_cluster:
        try:
            from dask.distributed import Client
        except ImportError:
            msg = "--scheduler/--local-cluster need the 'dask' extra: pip install 'vfc[dask]'"
            raise VfcError(msg) from None
        if args.scheduler:
            try:
                client = Client(args.scheduler, timeout=10)
            except (OSError, ValueError, TypeError) as exc:  # unreachable, or not an address
                raise VfcError(f"--scheduler {args.scheduler}: {exc}") from None
        else:
            from vfc.montecarlo.cluster import local_cluster

            cluster = local_cluster(args.local_cluster)  # cores // N threads each, one numba thread a task
            client = Client(cluster)
    t0 = time.perf_counter()
    try:
        summary = main_run(cfg, specs, args.n, args.seed, Path(args.out), args.duration, chunk=args.chunk,
                           workers=args.workers, client=client, plots=not args.no_plots, pair=pair,
                           model=args.model)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    wall = time.perf_counter() - t0
    from vfc.montecarlo import verdict

    who = f"{summary['controller']}{', shaped' if summary['shape'] else ''}, model {args.model}"
    print(f"vfc montecarlo: {summary['n']} vehicles ({who}) in {wall:.1f} s; "
          f"{verdict(summary)}; wrote {args.out}/runs.csv, summary.json"
          + (f" and {len(summary['plots'])} plots" if summary["plots"] else ""))  # fmt: skip
    return 0


def _swarm(args: argparse.Namespace) -> int:
    from vfc import config
    from vfc.bus.options import bus_config
    from vfc.bus.swarm import run_swarm

    check_speed(args.speed)  # fail here, once, rather than in N vehicle processes
    check_positive("--zenoh-state-rate", args.zenoh_state_rate, "Hz")
    config.load(args.config)
    extra = ["--log", args.log, f"--zenoh-state-rate={args.zenoh_state_rate}"]
    return run_swarm(args.count, args.base_sysid, args.config, args.speed, bus_config(args), extra)


def _router(args: argparse.Namespace) -> int:
    from vfc.bus.options import bus_config
    from vfc.bus.router import run_router

    return run_router(bus_config(args))


def _swarm_and_router_parsers(sub: argparse._SubParsersAction) -> None:
    from vfc.bus.options import add_zenoh_options

    sw = sub.add_parser("swarm", help="N vehicles (one `vfc run` each) behind one Zenoh router (docs/bus.md)")
    sw.add_argument("--config", required=True, help=CONFIG_HELP + " of every vehicle")
    sw.add_argument("--count", type=int, required=True, help="number of vehicles")
    sw.add_argument("--base-sysid", type=int, default=1, help="MAVLink sysid of the first vehicle")
    sw.add_argument("--speed", default="1", help=SPEED_HELP)
    sw.add_argument("--log", default="warning", choices=LOG_LEVELS, help="the vehicles' log level")
    add_zenoh_options(sw, rates=True, role="router")
    sw.set_defaults(func=_swarm)
    ro = sub.add_parser("router", help="a Zenoh router (eclipse-zenoh's router mode) until SIGINT/SIGTERM")
    add_zenoh_options(ro, role="router")
    ro.set_defaults(func=_router)


def _add_run_options(run: argparse.ArgumentParser) -> None:
    run.add_argument(
        "--params",
        default=None,
        metavar="FILE",
        help="persist parameters changed at run time in FILE (TOML, written atomically) and load them "
        "at start (default: none, nothing persisted)",
    )
    run.add_argument(
        "--tlog", default=None, metavar="FILE", help="append every frame sent and received (default: none)"
    )
    run.add_argument(
        "--signing-key",
        default=None,
        metavar="FILE",
        help="MAVLink 2 signing key: 32 bytes or 64 hex digits (default: none, unsigned)",
    )
    run.add_argument(
        "--signing-allow-unsigned",
        default="HEARTBEAT,RADIO_STATUS",
        metavar="NAMES",
        help="messages still accepted unsigned when signing is on (comma-separated; '' for none)",
    )
    run.add_argument(
        "--signing-state",
        default=None,
        metavar="FILE",
        help="where the last signing timestamp is kept (default: the key file + .timestamp)",
    )


CONFIG_HELP = "TOML config file, or a preset name (consistent, paper)"
SPEED_HELP = "1 = real time, N = N times faster (same flight), max = as fast as the machine goes"
LOG_LEVELS = ("debug", "info", "warning")


def build_parser() -> argparse.ArgumentParser:
    from vfc.bus.options import add_zenoh_options
    from vfc.cliparse import Parser

    ap = Parser(prog="vfc", description="A MAVLink-speaking virtual flight controller.")
    sub = ap.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("sim", help="fly the config's scenario offline and write telemetry, metrics, report")
    sim.add_argument("--config", required=True, help=CONFIG_HELP + ", e.g. configs/consistent.toml")
    sim.add_argument("--out", required=True, help="output folder (created if missing)")
    sim.add_argument("--duration", type=float, default=None,
                     help="s of simulated time, > 0 (default: the config's sim.duration)")
    sim.add_argument("--no-plots", action="store_true", help="skip plots and report.md")
    sim.set_defaults(func=_sim)
    par = sub.add_parser("params", help="list the parameter table")
    par.add_argument("--markdown", action="store_true", help="as a Markdown table (docs/parameters.md)")
    par.set_defaults(func=_params)
    run = sub.add_parser(
        "run", help="the live vehicle: real-time loop behind a MAVLink autopilot (PX4 identity)"
    )
    run.add_argument("--config", required=True, help=CONFIG_HELP + ", e.g. configs/consistent.toml")
    run.add_argument("--sysid", type=int, default=1, help="MAVLink system id, 1-255")
    run.add_argument("--speed", default="1", help=SPEED_HELP)
    run.add_argument("--gcs", default="udpout:127.0.0.1:14550",
                     help="ground-station link (QGroundControl, MAVProxy): a pymavlink connection string, "
                     "or none")
    run.add_argument("--api", default="udpout:127.0.0.1:14540",
                     help="API link (MAVSDK, scripts): a pymavlink connection string, or none")
    run.add_argument("--link", action="append", default=[], metavar="URL",
                     help="another link, a pymavlink connection string (repeatable; default: none)")
    run.add_argument("--duration", type=float, default=None,
                     help="stop after this many s of simulated time (default: run until SIGINT/SIGTERM)")
    run.add_argument("--scenario", action="store_true", help="fly the config's scenario as `vfc sim` does")
    run.add_argument("--log", default="info", choices=LOG_LEVELS, help="log level")
    add_zenoh_options(run, rates=True)
    _add_run_options(run)  # --params, --tlog, --signing-* (vfc/crash_safety.py)
    run.set_defaults(func=_run)
    _swarm_and_router_parsers(sub)
    mc = sub.add_parser("montecarlo", help="N vehicles drawn around a config, flown as arrays: Table 3 rates")
    mc.add_argument("--config", required=True, help=CONFIG_HELP + ", e.g. configs/consistent.toml")
    mc.add_argument("--n", type=int, required=True, help="number of vehicles")
    mc.add_argument("--out", required=True, help="output folder: runs.csv, summary.json, PNG plots")
    mc.add_argument("--duration", type=float, default=None,
                    help="s of simulated time, > 0 (default: the config's sim.duration)")
    mc.add_argument("--vary", action="append", default=[], metavar="NAME=SPEC",
                    help="NAME=rel|abs:uniform|normal:A,B, e.g. VEH_MASS=rel:uniform:-0.2,0.2 (repeatable; "
                    "NAME may also be PULSE_SCALE or J_SCALE; default: nothing varied)")
    mc.add_argument("--seed", type=int, default=0, help="random seed (same seed, same results)")
    mc.add_argument("--controller", choices=("nftsm", "pid"), default=None,
                    help="controller of every vehicle (default: the config's CTL_CONTROLLER)")
    mc.add_argument("--shape", action="store_true",
                    help="fly each step shaped as the live vehicle shapes an OFFBOARD step (SCN_SHAPE; "
                    "default: off, the config's; raw in the shipped configs)")
    mc.add_argument("--chunk", type=int, default=1000, help="vehicles per batch")
    mc.add_argument("--workers", type=int, default=1, help="local processes")
    mc.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="dask.distributed scheduler address, extra 'dask' (default: none, local)")
    mc.add_argument("--local-cluster", type=int, default=0, metavar="N",
                    help="start a local Dask cluster of N worker processes, cores // N threads each "
                    "(default: 0, none)")
    mc.add_argument("--map", default=None, metavar="A,B",
                    help="two --vary names for the pass/fail map (default: the first two varied)")
    mc.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    mc.add_argument("--model", choices=("true", "nominal"), default="true",
                    help="what each controller is built from: its drawn vehicle (true, default) or the "
                    "config's nominal one (nominal: mass, inertia, motor constants and torque bounds "
                    "unknown to the controller)")
    mc.set_defaults(func=_montecarlo)
    return ap


def main(argv: list[str] | None = None) -> int:
    from vfc.cliparse import run_main

    def go() -> int:
        args = build_parser().parse_args(argv)
        return int(args.func(args))

    return run_main("vfc", go, (VfcError,))


if __name__ == "__main__":
    raise SystemExit(main())
