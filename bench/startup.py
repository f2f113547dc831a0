"""Start-up: how long a person or an MES waits before grindcell does anything, one run.

Each figure is the wall time of fresh processes (median and worst of ``--repeats``), beside the
floor measured in the same run — ``python -c "import numpy"`` — and as a ratio to it:

- ``grindcell --version`` / ``--help``: the console script as pyproject.toml declares it;
- ``grindcell calibrate`` of 80 poses (the dataset made with ``grindcell simulate`` first);
- each service process ready on the bus: ``python -m services.<name>`` started → its liveliness
  token seen by a session here (the process listens on its own loopback port);
- the gateway ready: ``python -m services.gateway`` started → ``/healthz`` answers 200;
- ``--demo``: ``grindcell cell-demo`` end to end, ``--hogs N`` CPU-bound processes beside it the
  whole time (the machine loaded as when the demo used to fail); prints its start-up time.

``--imports`` adds where ``grindcell calibrate``'s start-up goes: ``python -X importtime`` of one
run, the modules with the most cumulative import time, and whether scipy.stats (a second) is
among them.

``--tree DIR`` runs the same commands from another source tree (e.g. a ``git archive`` of the
commit before), printed beside this one, so before and after are measured in one run.

Goals (issue 16): ``--version`` and ``--help`` ≤ 2× the floor, calibrate ≤ 1.0 s, each service
≤ 2 s, the gateway ≤ 3 s.

Run: ``python bench/startup.py [--repeats 5] [--tree /tmp/before] [--demo --hogs 2]``.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import zenoh

from schemas.topics import SERVICES, Topics
from services.bus import BusSettings, bus_session
from services.cell.gateway_process import GatewayProcess
from services.cell.launcher import service_env
from services.cell.ports import free_base_port

ROOT = Path(__file__).resolve().parents[1]
FLOOR = "python -c 'import numpy' (floor)"
GOALS = {"--version": 2.0, "--help": 2.0}  # × the floor
GOALS_S = {"calibrate 80 poses": 1.0, "gateway ready": 3.0, **{f"{s} on the bus": 2.0 for s in SERVICES}}


def _entry_code(tree: Path = ROOT) -> str:
    """What the ``grindcell`` console script of ``tree`` runs (its pyproject.toml's [project.scripts])."""
    target = tomllib.loads((tree / "pyproject.toml").read_text())["project"]["scripts"]["grindcell"]
    module, func = target.split(":")
    return f"import sys; sys.argv[0] = 'grindcell'; from {module} import {func}; sys.exit({func}())"


def _env(tree: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(tree)}


def _timed(command: Sequence[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(command, env=env, capture_output=True, check=False)
    took = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(
            f"{' '.join(command)[:120]} exited {proc.returncode}: {proc.stderr.decode()[-400:]}"
        )
    return took


def _on_bus(service: str, env: dict[str, str]) -> float:
    """``python -m services.<service>`` started → its liveliness token seen, s. The session here
    listens first and the service connects to it (as a service connects to a router that is up)."""
    cell = "bench-startup"
    port = free_base_port(2)
    here, own = f"tcp/127.0.0.1:{port}", f"tcp/127.0.0.1:{port + 1}"
    child_env = service_env(service, cell, port, [service], {"GRINDCELL_LOG_LEVEL": "WARNING"})
    child_env.update(
        {
            "PYTHONPATH": env["PYTHONPATH"],
            "GRINDCELL_LISTEN": f'["{own}"]',
            "GRINDCELL_CONNECT": f'["{here}"]',
        }
    )
    seen = threading.Event()
    topics = Topics(cell)
    settings = BusSettings(cell_id=cell, listen=(here,), lease_ms=1000)  # type: ignore[arg-type]

    def on_token(sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT and topics.service_of(str(sample.key_expr)) == service:
            seen.set()

    with bus_session(settings) as session:
        sub = session.liveliness().declare_subscriber(topics.alive_any, on_token, history=True)
        t0 = time.perf_counter()
        process = subprocess.Popen(
            [sys.executable, "-m", f"services.{service}"],
            env=child_env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            while not seen.wait(0.01):
                if process.poll() is not None:
                    raise RuntimeError(f"{service} exited with {process.returncode} while starting")
                if time.perf_counter() - t0 > 120:
                    raise RuntimeError(f"{service}: no liveliness token after 120 s")
            return time.perf_counter() - t0
        finally:
            sub.undeclare()
            process.terminate()
            process.wait(10)


def _gateway_ready(env: dict[str, str]) -> float:
    with tempfile.TemporaryDirectory() as d:
        extra = {"GRINDCELL_LOG_LEVEL": "WARNING", "PYTHONPATH": env["PYTHONPATH"]}
        gw = GatewayProcess("bench-startup", free_base_port(1), Path(d), [], "gck_" + "b" * 32, extra)
        t0 = time.perf_counter()
        gw.launch()
        try:
            while not gw.answers():
                if time.perf_counter() - t0 > 120:
                    raise RuntimeError("the gateway did not answer within 120 s")
                time.sleep(0.02)
            return time.perf_counter() - t0
        finally:
            gw.stop()


def _row(name: str, times: list[float], floor: float, others: list[float] | None) -> str:
    med, worst = statistics.median(times), max(times)
    goal = ""
    if name in GOALS:
        goal = f"goal ≤ {GOALS[name]:g}× floor: {'met' if med <= GOALS[name] * floor else 'NOT met'}"
    elif name in GOALS_S:
        goal = f"goal ≤ {GOALS_S[name]:g} s: {'met' if med <= GOALS_S[name] else 'NOT met'}"
    line = f"{name:<34} {med:7.3f} {worst:7.3f} {med / floor:6.1f}×"
    if others is not None:
        other = statistics.median(others)
        line += f"   {other:7.3f} {max(others):7.3f} {other / floor:6.1f}×"
    return f"{line}   {goal}"


def _hog(stop: Any) -> None:
    x = 0
    while not stop.is_set():
        for _ in range(100_000):
            x += 1


@contextmanager
def _hogs(n: int) -> Iterator[None]:
    stop = mp.Event()
    procs = [mp.Process(target=_hog, args=(stop,), daemon=True) for _ in range(n)]
    for p in procs:
        p.start()
    try:
        yield
    finally:
        stop.set()
        for p in procs:
            p.join(5)


def _demo(hogs: int) -> None:
    with tempfile.TemporaryDirectory() as d, _hogs(hogs):
        time.sleep(2.0)  # let the load average see the hogs
        load = os.getloadavg()[0]
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-c", _entry_code(), "cell-demo", "-o", str(Path(d) / "demo")],
            env=_env(ROOT),
            capture_output=True,
            text=True,
            check=False,
        )
        took = time.perf_counter() - t0
    up = [ln for ln in proc.stdout.splitlines() if ln.startswith("cell and gateway up in")]
    print(
        f"\ncell-demo beside {hogs} CPU hog(s) (load average {load:.1f} at the start): "
        f"exit {proc.returncode}, {took:.1f} s end to end; {up[0] if up else 'no start-up line'}"
    )
    if proc.returncode != 0:
        print(proc.stderr.strip()[-800:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--tree", type=Path, help="Another source tree, measured beside this one.")
    parser.add_argument("--demo", action="store_true", help="Also run cell-demo beside CPU hogs.")
    parser.add_argument("--hogs", type=int, default=2, help="CPU hogs beside the demo.")
    parser.add_argument("--no-services", action="store_true", help="Skip the bus and gateway rows.")
    parser.add_argument("--imports", action="store_true", help="Also break calibrate's imports down.")
    args = parser.parse_args()
    trees = [ROOT] + ([args.tree.resolve()] if args.tree else [])

    with tempfile.TemporaryDirectory() as d:
        dataset, result = Path(d) / "run.json", Path(d) / "result.json"
        sim = [sys.executable, "-c", _entry_code(), "simulate", "-o", str(dataset), "--poses", "80"]
        _timed(sim, _env(ROOT))
        cases: dict[str, Callable[[Path], float]] = {
            "python -c 'import numpy' (floor)": lambda t: _timed(
                [sys.executable, "-c", "import numpy"], _env(t)
            ),
            "--version": lambda t: _timed([sys.executable, "-c", _entry_code(t), "--version"], _env(t)),
            "--help": lambda t: _timed([sys.executable, "-c", _entry_code(t), "--help"], _env(t)),
            "calibrate 80 poses": lambda t: _timed(
                [sys.executable, "-c", _entry_code(t), "calibrate", str(dataset), "-o", str(result)], _env(t)
            ),
        }
        if not args.no_services:
            for s in SERVICES:
                cases[f"{s} on the bus"] = lambda t, s=s: _on_bus(s, _env(t))
            cases["gateway ready"] = lambda t: _gateway_ready(_env(t))
        times: dict[str, list[list[float]]] = {name: [[] for _ in trees] for name in cases}
        for _ in range(args.repeats):  # interleaved: the trees and cases see the same load
            for name, case in cases.items():
                for i, tree in enumerate(trees):
                    os.chdir(tree)  # `python -c` and `-m` put the working directory first on sys.path
                    times[name][i].append(case(tree))
        os.chdir(ROOT)

    floor = statistics.median(times[FLOOR][0])
    load = os.getloadavg()[0]
    print(f"start-up, wall s over {args.repeats} repeats; load average {load:.1f} on {os.cpu_count()} cores")
    head = f"{'':<34} {'median':>7} {'worst':>7} {'×floor':>7}"
    if args.tree:
        head += f"   {'before':>7} {'worst':>7} {'×floor':>7}   ({args.tree})"
    print(head)
    for name, per_tree in times.items():
        print(_row(name, per_tree[0], floor, per_tree[1] if args.tree else None))
    if args.imports:
        _imports()
    if args.demo:
        _demo(args.hogs)


def _imports(top: int = 12) -> None:
    """``python -X importtime`` of one ``calibrate`` of 80 poses: the biggest cumulative imports."""
    with tempfile.TemporaryDirectory() as d:
        dataset = Path(d) / "run.json"
        _timed(
            [sys.executable, "-c", _entry_code(), "simulate", "-o", str(dataset), "--poses", "80"], _env(ROOT)
        )
        proc = subprocess.run(
            [
                sys.executable,
                "-X",
                "importtime",
                "-c",
                _entry_code(),
                "calibrate",
                str(dataset),
                "-o",
                str(Path(d) / "r.json"),
            ],
            env=_env(ROOT),
            capture_output=True,
            text=True,
            check=False,
        )
    rows = []
    for line in proc.stderr.splitlines():
        if line.startswith("import time:") and "|" in line and not line.rstrip().endswith("package"):
            _, cumulative, name = line.split("|")
            depth = (len(name) - len(name.lstrip())) // 2
            rows.append((int(cumulative), depth, name.strip()))
    total = sum(c for c, depth, _ in rows if depth == 0)
    print(
        f"\ncalibrate 80 poses: {total / 1e6:.2f} s of imports (python -X importtime, one run); the biggest:"
    )
    for cumulative, depth, name in sorted((r for r in rows if r[1] <= 1), reverse=True)[:top]:
        print(f"  {cumulative / 1e3:8.1f} ms  {'  ' * depth}{name}")
    scipy = sorted({name for _, _, name in rows if name.startswith("scipy.") and name.count(".") == 1})
    print(f"  scipy packages imported: {', '.join(scipy) or 'none'}")


if __name__ == "__main__":
    main()
