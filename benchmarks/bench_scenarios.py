"""Wall time of the whole shipped scenario set, co-simulated, before and after a change, side by side.

Run:  python benchmarks/bench_scenarios.py [BEFORE_REVISION]     (default: b18b5f4, the pythonfmu plant)

Checks ``BEFORE_REVISION`` out into a temporary git worktree and runs
``servo-energy run SCENARIO --json`` for every file in ``scenarios/`` with that
revision's package (``PYTHONPATH``), then the same with this tree's; each side
builds its FMUs first (not timed).  Prints a markdown table for docs/performance.md
with the closed-form optimum of each, which must agree.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from servo_energy.machine_cycle import is_machine_cycle

ROOT = Path(__file__).resolve().parents[1]


def run_all(tree: Path, fmus: Path) -> tuple[dict[str, float], dict[str, float]]:
    """Per scenario: (wall seconds, closed-form optimal energy J) with the package in ``tree``."""
    environment = {**os.environ, "PYTHONPATH": str(tree / "src")}
    command = [sys.executable, "-m", "servo_energy"]
    subprocess.run(
        [*command, "build-fmus", "--out", str(fmus), "--json"],
        env=environment,
        check=True,
        capture_output=True,
    )
    seconds, optima = {}, {}
    for scenario in sorted(p for p in (tree / "scenarios").glob("*.toml") if not is_machine_cycle(p)):
        start = time.perf_counter()
        done = subprocess.run(
            [*command, "run", str(scenario), "--fmus", str(fmus), "--json"],
            env=environment,
            check=True,
            capture_output=True,
            text=True,
            cwd=tree,
        )
        seconds[scenario.stem] = time.perf_counter() - start
        optima[scenario.stem] = json.loads(done.stdout)["optimum"]["cosim"]["energy_cosim"]
    return seconds, optima


def main() -> None:
    before_revision = sys.argv[1] if len(sys.argv) > 1 else "b18b5f4"
    with tempfile.TemporaryDirectory() as scratch:
        worktree = Path(scratch) / "before"
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(worktree), before_revision],
            check=True,
            capture_output=True,
        )
        try:
            before, before_optima = run_all(worktree, Path(scratch) / "fmus_before")
        finally:
            subprocess.run(
                ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(worktree)], check=True
            )
        after, after_optima = run_all(ROOT, Path(scratch) / "fmus_after")
    header = f"| shipped scenario | before ({before_revision}) / s | after / s | speed-up | optimum, J |"
    print(header.replace("optimum, J", "optimum, J (before → after)"))
    print("|---|---|---|---|---|")
    for name in before:
        print(
            f"| {name} | {before[name]:.1f} | {after[name]:.1f} | {before[name] / after[name]:.1f}× | "
            f"{before_optima[name]:.3f} → {after_optima[name]:.3f} |"
        )
    total_before, total_after = sum(before.values()), sum(after.values())
    ratio = total_before / total_after
    print(f"| **all eight** | **{total_before:.0f}** | **{total_after:.0f}** | **{ratio:.1f}×** | |")


if __name__ == "__main__":
    main()
