"""What a whole ``coopmj run`` costs beside its simulation loop: the command breakdown.

Runs ``coopmj run scenarios/mujoco_circle.yaml`` as a user does, each time in a fresh
process, and reads the loop's own wall time from the run's ``metrics.json``:

- cold: the first run after an install: a copy of the package without bytecode (as after
  ``pip install -e``) and an empty numba cache (``NUMBA_CACHE_DIR`` pointed at a new
  folder); with the loop's kernels compiled at install (``coopmj.aot``) nothing is
  compiled but the package's bytecode, without them numba compiles the kernels;
- warm: the same command again (median of ``--repeat``), with figures and with
  ``--no-figures``;
- the same cold and warm ``--no-figures`` runs with ``COOPMJ_KERNELS=jit`` (numba's JIT,
  as before the kernels were compiled at install), interleaved with the others;
- in one more warm process, the parts timed in order: imports, scenario load and checks,
  plant build (kernel cache load included), loop, files without figures, figures;
- a large run (``--large``, default 500 robots for 60 s, ring graph, as in
  ``throughput.py``), ``--no-figures``, in its own process, the way ``coopmj run`` records
  it (its series spooled in the run directory's staging folder), with numba and bytecode
  caches of its own: ``coopmj run`` itself on empty caches (the first run), then in one
  warm process the files' write time and the peak resident memory after the imports, the
  plant build, the loop and the files, then ``coopmj run`` again, warm; the commands'
  wall times and peaks are ``wait4``'s, of that process alone.

Results go into ``benchmarks/results.json`` under ``command`` (other keys are kept), with a
markdown table under ``command_table``. Times are host-dependent; the ratios (warm run over
loop, cold over warm) are what the targets are about.

Usage:  python benchmarks/command.py [--out benchmarks/results.json] [--repeat 3]
                                    [--large 500 60 | --no-large]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

SCENARIO = "scenarios/mujoco_circle.yaml"

_PARTS = """
import json, sys, time
t0 = time.perf_counter()
from coopmj.cli.load import load_setup
from coopmj.cli.run import warn_feasibility
from coopmj.figures.write import run_figures
from coopmj.sim.loop import build_controller, make_plant
from coopmj.sim.output import RunDirectory
from coopmj.sim.runner import simulate
t1 = time.perf_counter()
setup = load_setup(sys.argv[1])
warn_feasibility(setup)
t2 = time.perf_counter()
plant = make_plant(setup, build_controller(setup))
t3 = time.perf_counter()
result = simulate(setup, plant=plant, progress=False)
t4 = time.perf_counter()
RunDirectory(sys.argv[2] + "/a").write(setup, result)
t5 = time.perf_counter()
RunDirectory(sys.argv[2] + "/b").write(setup, result, figures=run_figures(setup, result))
t6 = time.perf_counter()
print(json.dumps({"imports": t1 - t0, "load and checks": t2 - t1, "plant build": t3 - t2,
                  "loop": t4 - t3, "files": t5 - t4, "files with figures": t6 - t5}))
"""


_LARGE = """
import json, resource, sys, time
from pathlib import Path

def peak():  # the process's peak resident memory so far [MB] (Linux: ru_maxrss in KiB)
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

from coopmj.cli.load import load_setup
from coopmj.sim.loop import build_controller, make_plant
from coopmj.sim.output import RunDirectory
from coopmj.sim.runner import simulate
memory = {"imports": peak()}
setup = load_setup(sys.argv[1])
out = RunDirectory(Path(sys.argv[2]))  # as the CLI does: the series spool in its staging
plant = make_plant(setup, build_controller(setup))
memory["plant build"] = peak()
result = simulate(setup, plant=plant, progress=False, spool=out.spool)
memory["loop and metrics"] = peak()
start = time.perf_counter()
out.write(setup, result)
files = time.perf_counter() - start
memory["files"] = peak()
size = sum(p.stat().st_size for p in Path(sys.argv[2]).iterdir()) / 2**20
print(json.dumps({"files_s": files, "files_mb": size, "loop_s": result.metrics["wall_time_s"],
                  "diverged": result.diverged, "peak_rss_mb": memory}))
"""


def _command_peak(scenario: Path, out: Path, env: dict[str, str]) -> tuple[float, float]:
    """``coopmj run scenario --no-figures`` as a user runs it: its wall time [s] and its
    peak resident memory [MB] (``wait4``'s ``ru_maxrss`` of that process alone)."""
    start = time.perf_counter()
    command = [sys.executable, "-m", "coopmj.cli", "run", str(scenario), "--quiet"]
    proc = subprocess.Popen([*command, "--no-figures", "--out", str(out)], env=env)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f"coopmj run exited with {proc.returncode}")
    return time.perf_counter() - start, usage.ru_maxrss / 1024


def measure_large(robots: int, duration: float) -> dict:
    """The large run (see the module docstring), with its own numba and bytecode caches:
    first the command on empty caches (the first run after an install), then
    the in-process parts and the command again, warm."""
    sys.path.insert(0, str(Path(__file__).parent))
    import yaml
    from throughput import mujoco_scenario  # the benchmark's grid of robots on a ring

    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        env = _first_run_env(tmp, "auto")
        scenario = tmp / "large.yaml"
        scenario.write_text(yaml.safe_dump(mujoco_scenario(robots, duration)))
        cold_s, cold_mb = _command_peak(scenario, tmp / "cold", env)
        out = subprocess.run(
            [sys.executable, "-c", _LARGE, str(scenario), str(tmp / "run")],
            check=True,
            capture_output=True,
            text=True,
            env=env,
        ).stdout
        warm_s, warm_mb = _command_peak(scenario, tmp / "warm", env)
    return {
        "robots": robots,
        "duration_s": duration,
        **json.loads(out),
        "command_s": warm_s,
        "command_peak_rss_mb": warm_mb,
        "cold_command_s": cold_s,
        "cold_command_peak_rss_mb": cold_mb,
    }


_KERNELS = """
from coopmj.aot.load import loop_kernels
k = loop_kernels()
print("compiled at install" if k.compiled else f"numba's JIT ({k.reason})")
"""


def _run(args: list[str], env: dict[str, str], out: Path) -> tuple[float, float]:
    """Wall time of one ``coopmj run`` and its loop's wall time (metrics.json)."""
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "coopmj.cli", "run", SCENARIO, "--quiet", "--out", str(out), *args],
        check=False,  # expect's verdict is not what is timed
        env=env,
        stdout=subprocess.DEVNULL,
    )
    wall = time.perf_counter() - start
    return wall, json.loads((out / "metrics.json").read_text())["wall_time_s"]


def _first_run_env(tmp: Path, kernels: str) -> dict[str, str]:
    """A process environment as after an editable install: its own copy of the package
    (with the compiled kernels, if built, and without bytecode: Python compiles the
    package's sources on the first run, as after ``pip install -e``) and an empty numba
    cache. Bytecode is written as a user's Python writes it (``PYTHONDONTWRITEBYTECODE``,
    set on some CI hosts, would make every run compile the package's sources again)."""
    import coopmj

    install = tmp / f"install-{kernels}"
    package = Path(coopmj.__file__).resolve().parent
    ignore = shutil.ignore_patterns("__pycache__")
    shutil.copytree(package, install / "coopmj", ignore=ignore)
    if not (package / "_data").is_dir():  # a source checkout: the models beside it
        shutil.copytree(package.parent / "models", install / "models")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return {
        **env,
        "PYTHONPATH": os.pathsep.join([str(install), env.get("PYTHONPATH", "")]).rstrip(os.pathsep),
        "NUMBA_CACHE_DIR": str(tmp / f"numba-{kernels}"),
        "COOPMJ_KERNELS": kernels,
    }


def measure(repeat: int) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        env, jit = _first_run_env(tmp, "auto"), _first_run_env(tmp, "jit")
        cold, cold_loop = _run(["--no-figures"], env, tmp / "cold")
        jit_cold, jit_cold_loop = _run(["--no-figures"], jit, tmp / "jit-cold")
        warm, jit_warm = [], []
        for k in range(repeat):
            warm.append(_run(["--no-figures"], env, tmp / f"w{k}"))
            jit_warm.append(_run(["--no-figures"], jit, tmp / f"jw{k}"))
        figs = [_run([], env, tmp / f"f{k}") for k in range(repeat)]
        kernels = subprocess.run(
            [sys.executable, "-c", _KERNELS],
            check=True,
            env=env,
            capture_output=True,
            text=True,
        ).stdout.strip()
        parts = json.loads(
            subprocess.run(
                [sys.executable, "-c", _PARTS, SCENARIO, str(tmp)],
                check=True,
                env=env,
                capture_output=True,
                text=True,
            ).stdout
        )
    warm_wall, warm_loop = (float(np.median(x)) for x in zip(*warm, strict=True))
    figs_wall, figs_loop = (float(np.median(x)) for x in zip(*figs, strict=True))
    jit_wall, jit_loop = (float(np.median(x)) for x in zip(*jit_warm, strict=True))
    return {
        "scenario": SCENARIO,
        "repeat": repeat,
        "kernels": kernels,
        "jit": {
            "cold_no_figures_s": jit_cold,
            "cold_loop_s": jit_cold_loop,
            "warm_no_figures_s": jit_wall,
            "warm_no_figures_loop_s": jit_loop,
            "warm_over_loop_no_figures": jit_wall / jit_loop,
            "cold_over_warm": jit_cold / jit_wall,
        },
        "cold_no_figures_s": cold,
        "cold_loop_s": cold_loop,
        "warm_no_figures_s": warm_wall,
        "warm_no_figures_loop_s": warm_loop,
        "warm_s": figs_wall,
        "warm_loop_s": figs_loop,
        "warm_over_loop_no_figures": warm_wall / warm_loop,
        "warm_over_loop": figs_wall / figs_loop,
        "cold_over_warm": cold / warm_wall,
        "parts_s": parts,
    }


def table(c: dict) -> list[str]:
    lines = [
        "| part of a warm `coopmj run` | wall [s] |",
        "|---|---|",
        *(f"| {k} | {v:.2f} |" for k, v in c["parts_s"].items()),
        "",
        "| whole command | wall [s] | over its loop |",
        "|---|---|---|",
        f"| warm, `--no-figures` | {c['warm_no_figures_s']:.2f} | "
        f"{c['warm_over_loop_no_figures']:.2f}x |",
        f"| warm, with figures | {c['warm_s']:.2f} | {c['warm_over_loop']:.2f}x |",
        f"| first run after an install, `--no-figures` | {c['cold_no_figures_s']:.2f} | "
        f"{c['cold_no_figures_s'] / c['cold_loop_s']:.2f}x ({c['cold_over_warm']:.2f}x the warm run) |",
    ]
    if "jit" in c:
        j = c["jit"]
        lines += [
            f"| numba's JIT (`COOPMJ_KERNELS=jit`): warm, `--no-figures` | "
            f"{j['warm_no_figures_s']:.2f} | {j['warm_over_loop_no_figures']:.2f}x |",
            f"| numba's JIT: first run (compiling), `--no-figures` | "
            f"{j['cold_no_figures_s']:.2f} | {j['cold_no_figures_s'] / j['cold_loop_s']:.2f}x "
            f"({j['cold_over_warm']:.2f}x its warm run) |",
            "",
            f"The loop's kernels: {c['kernels']}.",
        ]
    if "large" in c:
        big = c["large"]
        lines += [
            "",
            f"| {big['robots']} robots, {big['duration_s']:g} s, `--no-figures` | measured |",
            "|---|---|",
            f"| loop | {big['loop_s']:.1f} s |",
            f"| files written ({big['files_mb']:.0f} MB) | {big['files_s']:.2f} s |",
            *(
                f"| peak resident memory after {part} | {mb:.0f} MB |"
                for part, mb in big["peak_rss_mb"].items()
            ),
        ]
        if "command_peak_rss_mb" in big:
            lines += [
                f"| `coopmj run --no-figures`, warm: wall, peak resident memory | "
                f"{big['command_s']:.1f} s, {big['command_peak_rss_mb']:.0f} MB |",
                f"| the same, first run after an install (empty numba and bytecode caches) | "
                f"{big['cold_command_s']:.1f} s, {big['cold_command_peak_rss_mb']:.0f} MB |",
            ]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="benchmarks/results.json")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument(
        "--large",
        nargs=2,
        type=float,
        default=(500, 60.0),
        metavar=("ROBOTS", "SECONDS"),
        help="the large run's robots and duration (default 500 60)",
    )
    parser.add_argument("--no-large", action="store_true", help="skip the large run")
    args = parser.parse_args()
    result = measure(args.repeat)
    if not args.no_large:
        result["large"] = measure_large(int(args.large[0]), args.large[1])
    lines = table(result)
    print("\n".join(lines))
    out = Path(args.out)
    data = json.loads(out.read_text()) if out.exists() else {}
    data.update(command=result, command_table=lines)
    out.write_text(json.dumps(data, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
