"""Benchmark the studies: the wall and CPU time of each stage, the share outside episodes, against the targets.

Runs each study script as a user would (a fresh process, ``--out`` under ``--root``), then reads the per-stage
timing it wrote (``<out>/study_timing.jsonl``, :mod:`sim2real.apps.study`) and prints one JSON object per study:
its stages, its total wall and CPU seconds (the script's process and every process it started) and whether the
total wall clock meets the target. Run it on a quiet machine for the wall-time targets::

    taskset -c 0,1 .venv/bin/python scripts/bench_study.py                  # both studies at their defaults
    .venv/bin/python scripts/bench_study.py --study paper -- --seeds 1      # arguments after -- go to the script

Targets (wall clock, 2 cores): the paper study <= 12 min, the transfer study <= 15 min.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path
from typing import Any

SCRIPTS = Path(__file__).resolve().parent
#: study -> (script, target wall minutes)
STUDIES = {"paper": ("reproduce_paper.py", 12.0), "transfer": ("transfer_study.py", 15.0)}


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_study(study: str, out: Path, extra: list[str]) -> dict[str, Any]:
    """Run one study script into ``out``; its timing summary."""
    script, target_min = STUDIES[study]
    command = [sys.executable, str(SCRIPTS / script), "--out", str(out), *extra]
    print("$", " ".join(command), flush=True)
    wall, cpu = time.perf_counter(), _children_cpu_s()
    code = subprocess.run(command, check=False).returncode
    wall, cpu = time.perf_counter() - wall, _children_cpu_s() - cpu
    timing_file = out / "study_timing.jsonl"
    stages = [json.loads(line) for line in timing_file.read_text().splitlines()] if timing_file.is_file() else []
    return {
        "study": study,
        "exit_code": code,
        "wall_s": round(wall, 1),
        "wall_min": round(wall / 60, 2),
        "cpu_s": round(cpu, 1),
        "target_wall_min": target_min,
        "meets_target": code == 0 and wall / 60 <= target_min,
        "stages": [s for s in stages if s["stage"] != "total"],
        "outside_cpu_share": next((s["outside_cpu_share"] for s in stages if s["stage"] == "total"), None),
    }


def parse_args(argv: list[str] | None = None) -> tuple[argparse.Namespace, list[str]]:
    argv = list(sys.argv[1:] if argv is None else argv)
    extra = argv[argv.index("--") + 1 :] if "--" in argv else []
    argv = argv[: argv.index("--")] if "--" in argv else argv
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--study", choices=[*STUDIES, "both"], default="both", help="which study (default both)")
    parser.add_argument("--root", type=Path, default=Path("outputs") / "bench_study", help="where the studies go")
    return parser.parse_args(argv), extra


def main(argv: list[str] | None = None) -> int:
    args, extra = parse_args(argv)
    stamp = datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    studies = list(STUDIES) if args.study == "both" else [args.study]
    results = [run_study(study, args.root / f"{study}_{stamp}", extra) for study in studies]
    for result in results:
        print(json.dumps(result))
    return 0 if all(r["exit_code"] == 0 for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
