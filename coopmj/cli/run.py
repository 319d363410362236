"""``coopmj validate`` and ``run``, and the summary ``run`` prints (``compare``:
:mod:`.compare`)."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from . import signals
from .errors import CliError
from .load import load_setup
from .render import add_video_options, prepare_video, video_options

if TYPE_CHECKING:
    from collections.abc import Mapping

    from ..scenario.build import Setup
    from ..sim.metrics import ExpectCheck, RunMetrics
    from ..sim.output import RunDirectory

__all__ = ["add_parsers", "summary", "warn_feasibility"]


def summary(metrics: RunMetrics) -> str:
    """The table ``coopmj run`` prints of a run's ``metrics.json``."""
    rows = [
        ("formation error, final [m]", metrics["formation_error_final"]),
        ("formation error, last 10 % max [m]", metrics["formation_error_tail_max"]),
        ("centroid error, final [m]", metrics["centroid_error_final"]),
        ("heading spread (eq. 23), final [rad]", metrics["heading_error_final"]),
        (
            "Lyapunov V, initial -> final",
            f"{metrics['lyapunov_initial']:.4g} -> {metrics['lyapunov_final']:.4g}",
        ),
        ("peak wheel torque [N m]", metrics["torque_peak"]),
    ]
    if metrics["expect"] is not None and "formation_error" in metrics["expect"]["checks"]:
        settled = metrics["settling_time_s"]
        rows.append(
            (
                "settling time (formation error below its bound) [s]",
                "never" if settled is None else settled,
            )
        )
    if "torque_saturation_fraction" in metrics:  # the MuJoCo plant's
        rows.append(("control steps at the torque limit", metrics["torque_saturation_fraction"]))
    if "wheel_slip_peak" in metrics:
        rows.append(("peak wheel slip [m/s]", metrics["wheel_slip_peak"]))
    if "network_message_loss_fraction" in metrics:  # a network model's (docs/network.md)
        rows += [
            ("messages lost", metrics["network_message_loss_fraction"]),
            (
                "message age used, mean / max [s]",
                f"{metrics['network_message_age_mean']:.3g} / "
                f"{metrics['network_message_age_max']:.3g}",
            ),
            ("link uptime", metrics["network_link_uptime_fraction"]),
            ("robots active at the end", f"{metrics['robots_active_final']:g}"),
        ]
    rows += [
        (
            "simulated / wall time [s]",
            f"{metrics['sim_time_s']:.3g} / {metrics['wall_time_s']:.3g}",
        ),
        ("real-time factor", metrics["real_time_factor"]),
    ]
    width = max(len(r[0]) for r in rows)
    lines = [f"{metrics['scenario']} ({metrics['plant']} plant, {metrics['robots']} robots)"]
    lines += [
        f"  {label:<{width}}  {v:.4g}" if isinstance(v, float) else f"  {label:<{width}}  {v}"
        for label, v in rows
    ]
    pr = metrics["per_robot"]
    lines.append(f"  {'robot':>5} {'m_eff':>8} {'m_hat':>8} {'I_eff':>8} {'I_hat':>8}")
    for j in range(metrics["robots"]):
        if j == 10 and metrics["robots"] > 12:
            lines.append(f"  ... {metrics['robots'] - 10} more in metrics.json")
            break
        lines.append(
            f"  {j:>5} {pr['mass_effective'][j]:8.3f} {pr['mass_estimate_final'][j]:8.3f} "
            f"{pr['inertia_effective'][j]:8.4f} {pr['inertia_estimate_final'][j]:8.4f}"
        )
    exp = metrics["expect"]
    if exp is None:
        lines.append("  expect: none")
    else:
        checks: Mapping[str, ExpectCheck] = exp["checks"]  # type: ignore[assignment]
        for key, c in checks.items():
            lines.append(
                f"  expect {key} < {c['below']:g} for t >= {exp['after']:g} s: max {c['max_after']:.3g} "
                f"{'PASS' if c['passed'] else 'FAIL'}"
            )
    return "\n".join(lines)


def warn_feasibility(setup: Setup) -> list[str]:
    """Print on stderr, one line each, what the reference needs beyond the robots' torque
    limit or traction (:mod:`coopmj.scenario.feasibility`) and, with a network model, how
    connected its graphs stay (:mod:`coopmj.scenario.connectivity`, notes and warnings);
    the exit status is not changed. Returns the warnings."""
    from ..scenario.connectivity import connectivity_notes
    from ..scenario.feasibility import feasibility_warnings

    warnings = feasibility_warnings(setup.scenario)
    for w in warnings:
        print(f"coopmj: warning: {w}", file=sys.stderr)
    if setup.network is not None:
        for line in connectivity_notes(setup.scenario):
            if line.startswith("warning: "):
                warnings.append(line.removeprefix("warning: "))
                print(f"coopmj: {line}", file=sys.stderr)
            else:
                print(f"coopmj: note: {line}", file=sys.stderr)
    return warnings


def _cmd_validate(args) -> int:
    setup = load_setup(args.file)
    g = setup.graph
    s = setup.scenario
    print(
        f"{args.file}: ok ({s.plant} plant, {setup.size} robots, {len(g.edges)} edges, "
        f"lambda_2(L) = {g.algebraic_connectivity():.4g})"
    )
    lam = g.damped_min_eigenvalue(setup.controller.mu_for(setup.size))
    if s.controller.law == "paper" and lam <= 1 / (4 * s.controller.k):
        print(
            f"note: law 'paper' with lambda_min(L + diag(mu)) = {lam:.4g} <= 1/(4 k3) = "
            f"{1 / (4 * s.controller.k):.4g}: V may rise (docs/math.md section 3)",
            file=sys.stderr,
        )
    warn_feasibility(setup)
    return 0


def _run_dir(args, name: str) -> RunDirectory:
    """The run directory, checked and staged before anything runs: ``--out``, or a new
    ``runs/<name>-<time>`` (with a suffix if a run started in the same second)."""
    from ..sim.output import OutputError, RunDirectory

    if args.out:
        path = Path(args.out)
    else:
        stem = Path("runs") / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}"
        path = next(
            p
            for k in range(1, 1000)
            if not (p := stem.with_name(f"{stem.name}-{k}" if k > 1 else stem.name)).exists()
        )
    try:
        return RunDirectory(path, force=args.force)
    except OutputError as exc:
        raise CliError(f"--out {exc}") from None


def _cmd_run(args) -> int:
    from ..figures.formats import format_error
    from ..sim.output import OutputError
    from ..sim.runner import simulate

    if (refusal := format_error(args.format)) is not None:
        raise CliError(refusal)
    video = video_options(args, missing=None if args.video else "--video")
    setup = load_setup(args.file, args.set)
    warn_feasibility(setup)
    hook, finish = None, None
    if args.video:
        prepare_video(Path(args.video), flag="--video")
    out = _run_dir(args, setup.scenario.name)
    spool = out.spool  # where a large run's series wait on disk, not in memory
    try:
        if args.video:
            from ..viz.render import video_hook

            hook, finish = video_hook(setup, Path(args.video), **video)
        with _mujoco_messages(setup) as messages:
            result = simulate(
                setup,
                progress=None if not args.quiet else False,
                on_sample=hook,
                keep_on_interrupt=True,
                spool=spool,
            )
        if finish is not None:
            finish()
        for text in dict.fromkeys(messages):  # each distinct warning once
            print(f"coopmj: warning: MuJoCo: {text.strip()}", file=sys.stderr)
        if not args.quiet:
            print(summary(result.metrics), flush=True)  # before the files: it is what was asked
        figures = None
        if not args.no_figures:
            from ..figures.write import run_figures

            figures = run_figures(setup, result, args.format)
        out.write(setup, result, figures=figures)
    except OutputError as exc:
        raise CliError(f"--out {exc}") from None
    except OSError as exc:  # the series' spool in the staging folder (a full disk)
        if not str(exc.filename or "").startswith(str(spool)):
            raise
        out.discard()
        raise CliError(f"--out cannot write {exc.filename}: {exc.strerror}") from None
    except KeyboardInterrupt:
        out.discard()
        print(
            f"coopmj: interrupted ({signals.name()}) while writing; nothing written",
            file=sys.stderr,
        )
        return signals.exit_status()
    except BaseException:
        out.discard()
        raise
    print(f"wrote {out.path}")
    if result.interrupted is not None:
        print(
            f"coopmj: interrupted ({signals.name()}) at t = {result.metrics['sim_time_s']:.4g} s; "
            f"kept what was recorded",
            file=sys.stderr,
        )
        return signals.exit_status()
    if result.diverged:
        print(f"coopmj: run stopped: {result.diverged} (kept what was recorded)", file=sys.stderr)
        return 1
    return 0 if result.metrics["expect_passed"] in (None, True) else 1


@contextmanager
def _mujoco_messages(setup: Setup) -> Iterator[list[str]]:
    """MuJoCo's warning texts of a run, collected instead of printed raw and appended to
    MUJOCO_LOG.TXT in the working folder (the plant stops at a warning anyway)."""
    if setup.scenario.plant != "mujoco":
        yield []
        return
    from ..plants.mujoco_plant import mujoco_warnings

    with mujoco_warnings() as messages:
        yield messages


def add_parsers(sub: argparse._SubParsersAction) -> None:
    """Register ``validate`` and ``run`` on the ``coopmj`` subparsers."""
    v = sub.add_parser("validate", help="check a scenario file and exit")
    v.add_argument("file")
    v.set_defaults(func=_cmd_validate)
    r = sub.add_parser("run", help="run a scenario headless and write metrics and figures")
    r.add_argument("file")
    r.add_argument(
        "--out",
        help="run directory, new or empty (default runs/<name>-<timestamp>/); written "
        "whole at the end or not at all",
    )
    r.add_argument("--force", action="store_true", help="replace a non-empty --out directory")
    r.add_argument(
        "--no-figures", action="store_true", help="skip the figures (metrics and series only)"
    )
    r.add_argument(
        "--format", default="png", help="the figures' file format: png (default), pdf or svg"
    )
    r.add_argument("--video", help="also render a video (MP4, or GIF by extension)")
    add_video_options(r, of="the --video")
    r.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    r.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario value, e.g. --set controller.adapt=false (repeatable)",
    )
    r.set_defaults(func=_cmd_run)
