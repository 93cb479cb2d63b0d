"""Mutation testing with cosmic-ray: each mutant of a module against the tests that cover it.

Run:  pip install -e '.[mutation]'
      python benchmarks/mutation.py src/servo_energy/regeneration.py \\
          --pytest "tests/test_piecewise.py -k 'not slow'" [--sample N] [--seed S] [--json out.json]
          [--lines 1-340] [--skip earlier.json]

Not in CI.  The repository is cloned to a scratch folder and the mutants are listed by
``cosmic-ray init`` (every operator cosmic-ray has); ``--sample N`` draws N of them at random.
Each is then tested two ways (benchmarks/mutation_fork.py):

- fast, for a change inside a function's body, a default or a module constant (most mutants):
  the mutated body swapped into the live function in a forked child that runs only the tests
  that execute the mutated line (from a baseline coverage run), those that have killed most
  mutants so far first, then the fastest, stopping at the first failure;
- on disk, for the rest (class bodies, a changed module value that is not plain data, a survivor
  whose constant another module imported, a pytest error): the mutant is written into a copy of
  the clone's ``src`` and all the given tests run in a fresh pytest, ``-x``, in the order the fast
  path found likeliest to kill (the tests that killed most mutants first), two such runs at a time
  by default, each outcome printed and saved as it ends.

Killed when a test fails or times out (a loop), survived when the tests pass, uncovered when no
test executes the line, incompetent when the mutant does not compile; mutations inside
annotations are counted apart (never evaluated under ``from __future__ import annotations``).
Tests that run the package in a subprocess (the CLI, the FMUs) see the mutant only on disk, so
give the fast path in-process tests, or pass ``--disk``: every mutant the fast path did not kill
then runs on disk too.  Each outcome is printed as it ends with its operator and
occurrence (``#k``: ``mutate_code(source, operator, k)`` rebuilds the mutant), so a stopped run
still names its survivors; at the end, the score and one line per survivor (operator, occurrence,
line, function, the mutated line) for docs/testing.md, where each survivor gets its reason.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import random
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import cast

try:
    from cosmic_ray.mutating import mutate_code
    from cosmic_ray.plugins import get_operator

    from mutation_fork import TIMEOUT_FACTOR
except ImportError:
    sys.exit("mutation.py: cosmic-ray is not installed: pip install -e '.[mutation]'")

ROOT = Path(__file__).resolve().parents[1]
# as mutation_fork.PYTEST: the warnings plugin stays
PYTEST = "-x -q -p no:cacheprovider"


def mutants(work: Path, module: str, test_command: str) -> list[dict[str, object]]:
    """Every mutation cosmic-ray makes of ``module``: its operator, occurrence, line and function."""
    config = work / "cosmic-ray.toml"
    config.write_text(
        "[cosmic-ray]\n"
        f'module-path = "{module}"\n'
        "timeout = 300.0\n"
        "excluded-modules = []\n"
        f"test-command = {json.dumps(test_command)}\n"
        '[cosmic-ray.distributor]\nname = "local"\n'
    )
    session = work / "session.sqlite"
    subprocess.run(["cosmic-ray", "init", str(config), str(session)], cwd=work, check=True)
    dumped = subprocess.run(
        ["cosmic-ray", "dump", str(session)], cwd=work, check=True, capture_output=True, text=True
    )
    return [json.loads(line)[0]["mutations"][0] for line in dumped.stdout.splitlines() if line.strip()]


@dataclass(frozen=True)
class DiskRun:
    """What a disk run needs: the clone, the module's path in it, the tests (pytest arguments),
    the fast path's kill order (a JSON file of test ids) and how long the tests may take (s)."""

    work: Path
    module: str
    tests: list[str]
    order: Path
    timeout: float


def disk_outcome(run: DiskRun, mutation: dict[str, object], tree: Path) -> str:
    """``killed``, ``survived`` or ``timeout`` (the fast path has already set aside the mutants
    that do not compile): the mutant written into ``tree``
    (a copy of the clone's ``src``, one per worker), the tests run ``-x`` in a fresh pytest in the
    fast path's kill order (benchmarks/mutation_order.py), the source restored.  No bytecode is
    written and the module's is removed first, so no run can load another's."""
    source = tree / Path(run.module).relative_to("src")
    original = source.read_text()
    operator = get_operator(str(mutation["operator_name"]))()
    mutated = mutate_code(original, operator, int(mutation["occurrence"]))  # type: ignore[call-overload]
    for stale in source.parent.glob(f"__pycache__/{source.stem}.*.pyc"):
        stale.unlink()
    env = {
        **os.environ,
        "CI": "true",
        "PYTHONPATH": f"{tree}{os.pathsep}{Path(__file__).parent}",
        "PYTHONDONTWRITEBYTECODE": "1",
        "MUTATION_ORDER": str(run.order),
        "OPENBLAS_NUM_THREADS": "1",
    }
    command = [sys.executable, "-m", "pytest", *PYTEST.split(), "-p", "mutation_order"]
    command += ["--basetemp", str(tree.parent / "tmp"), *run.tests]
    source.write_text(mutated)
    try:
        done = subprocess.run(command, cwd=run.work, env=env, capture_output=True, timeout=run.timeout)
    except subprocess.TimeoutExpired:
        return "timeout"
    finally:
        source.write_text(original)
    return "survived" if done.returncode == 0 else "killed"


def disk_outcomes(
    run: DiskRun, chosen: list[dict[str, object]], outcomes: list[str], parallel: int, json_path: Path | None
) -> int:
    """Test every mutant whose outcome is ``disk`` on disk, ``parallel`` at a time, each worker in
    its own copy of ``src``; each outcome is printed and saved (:func:`save`) as it ends.  Returns
    how many there were."""
    waiting = [index for index, o in enumerate(outcomes) if o == "disk"]
    trees: queue.Queue[Path] = queue.Queue()
    for worker in range(parallel):
        tree = run.work / f"disk{worker}" / "src"
        shutil.copytree(run.work / "src", tree, ignore=shutil.ignore_patterns("__pycache__"))
        trees.put(tree)

    def test(index: int) -> tuple[int, str]:
        tree = trees.get()
        try:
            return index, disk_outcome(run, chosen[index], tree)
        finally:
            trees.put(tree)

    with ThreadPoolExecutor(max_workers=parallel) as pool:
        for done, (index, found) in enumerate(pool.map(test, waiting), start=1):
            outcomes[index] = found
            save(json_path, chosen, outcomes)
            line = chosen[index]["start_pos"][0]  # type: ignore[index]
            print(
                f"disk {done}/{len(waiting)}: line {line} {chosen[index]['operator_name']} "
                f"#{chosen[index]['occurrence']}: {found}",
                flush=True,
            )
    return len(waiting)


def fast_outcomes(
    work: Path, module: str, test_args: list[str], chosen: list[dict[str, object]], parallel: int
) -> tuple[list[str], dict[str, object]]:
    """Each mutant's outcome on the fast path (benchmarks/mutation_fork.py, run in the clone), and
    the fork's whole results (the baseline's failures and seconds, the kill order)."""
    plan, results = work / "mutation_plan.json", work / "mutation_results.json"
    plan.write_text(
        json.dumps({"module_path": module, "pytest": test_args, "mutants": chosen, "parallel": parallel})
    )
    env = {**os.environ, "CI": "true", "PYTHONPATH": str(work / "src"), "OPENBLAS_NUM_THREADS": "1"}
    fork = Path(__file__).with_name("mutation_fork.py")
    subprocess.run([sys.executable, str(fork), str(plan), str(results)], cwd=work, env=env, check=True)
    found = json.loads(results.read_text())
    if found["baseline_failed"]:
        print(f"left out, failing unmutated: {', '.join(found['baseline_failed'])}")
    return [str(m["outcome"]) for m in found["mutants"]], found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("module", help="the module to mutate, e.g. src/servo_energy/regeneration.py")
    parser.add_argument(
        "--pytest", required=True, help='the tests to run, as pytest arguments: "FILES [-k EXPR]"'
    )
    parser.add_argument("--sample", type=int, help="test N mutants drawn at random (default: all)")
    parser.add_argument("--seed", type=int, default=1, help="the draw's seed")
    parser.add_argument(
        "--lines",
        help="only the mutants on these lines, e.g. 233,285 or 1-340 (check that a new test kills them)",
    )
    parser.add_argument(
        "--skip",
        type=Path,
        action="append",
        default=[],
        help="leave out the mutants an earlier --json run of the same source tested, not those still "
        "waiting for the disk (repeatable)",
    )
    parser.add_argument(
        "--parallel", type=int, default=2, help="mutants tested at a time, in memory or on disk (default 2)"
    )
    parser.add_argument(
        "--json", type=Path, help="write every mutant and its outcome here, updated as each disk run ends"
    )
    parser.add_argument(
        "--disk",
        action="store_true",
        help="test on disk every mutant the fast path did not kill (for a module its tests run in a "
        "subprocess, such as the CLI, which the fast path's coverage cannot see)",
    )
    args = parser.parse_args()
    if not (ROOT / args.module).is_file():
        parser.error(
            f"module: no file {args.module!r} in {ROOT} (give its path, e.g. src/servo_energy/plant.py)"
        )
    wanted = line_numbers(args.lines) if args.lines else None
    if wanted == set():
        parser.error(f"--lines: {args.lines!r} is not a comma-separated list of line numbers or ranges a-b")
    try:
        tested = {
            identity(m) for path in args.skip for m in json.loads(path.read_text()) if m["outcome"] != "disk"
        }
    except (OSError, ValueError, KeyError, TypeError) as error:
        parser.error(f"--skip: not a --json file of mutants ({error})")
    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="servo_energy_mutation_") as scratch:
        work = Path(scratch) / "repo"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(work)], check=True)
        command = f"env CI=true PYTHONPATH={work / 'src'} {sys.executable} -m pytest {PYTEST} {args.pytest}"
        found = mutants(work, args.module, command)
        found.sort(key=lambda m: (m["start_pos"], m["operator_name"], m["occurrence"]))
        if not tested <= {identity(m) for m in found}:
            parser.error(
                "--skip: a file lists mutants this source does not have (another version? an edit shifts "
                "the occurrences after it)"
            )
        found = [
            m
            for m in found
            if identity(m) not in tested and (wanted is None or m["start_pos"][0] in wanted)  # type: ignore[index]
        ]
        chosen = (
            found
            if args.sample is None
            else random.Random(args.seed).sample(found, min(args.sample, len(found)))
        )
        tests = shlex.split(args.pytest)
        outcomes, fast = fast_outcomes(work, args.module, tests, chosen, args.parallel)
        if args.disk:
            outcomes = ["disk" if o in ("survived", "uncovered") else o for o in outcomes]
        save(args.json, chosen, outcomes)
        order = work / "kill_order.json"
        order.write_text(json.dumps(fast["kill_order"]))
        timeout = 60.0 + TIMEOUT_FACTOR * float(fast["baseline_seconds"])  # type: ignore[arg-type]
        on_disk = disk_outcomes(
            DiskRun(work, args.module, tests, order, timeout), chosen, outcomes, args.parallel, args.json
        )
        lines = (work / args.module).read_text().splitlines()
    report(args.module, len(found), args.seed if args.sample else None, chosen, outcomes, lines)
    print(f"{on_disk} mutants tested on disk; {time.monotonic() - started:.0f} s in all")


def line_numbers(text: str) -> set[int]:
    """The lines ``233,285`` or ``1-340`` name (both ends included); empty if any part is not a
    line number or a range of them."""
    lines: set[int] = set()
    for part in text.split(","):
        first, dash, last = part.strip().partition("-")
        if not (first.isdigit() and (last if dash else first).isdigit()):
            return set()
        lines.update(range(int(first), int(last if dash else first) + 1))
    return lines


def identity(mutant: dict[str, object]) -> tuple[str, int, int, int]:
    """What names one mutant of one source: its operator, occurrence and start."""
    line, column = cast("list[int]", mutant["start_pos"])
    return str(mutant["operator_name"]), cast(int, mutant["occurrence"]), line, column


def save(path: Path | None, chosen: list[dict[str, object]], outcomes: list[str]) -> None:
    """Every mutant and its outcome so far (``disk`` while still waiting for its disk run) to
    ``path``, rewritten whole each time, so that a stopped run keeps what it has measured."""
    if path is not None:
        path.write_text(json.dumps([{**m, "outcome": o} for m, o in zip(chosen, outcomes, strict=True)]))


def report(
    module: str,
    listed: int,
    seed: int | None,
    chosen: list[dict[str, object]],
    outcomes: list[str],
    lines: list[str],
) -> None:
    """The score (killed of the mutants tested: annotations and incompetent ones left out) and
    one line per survivor and uncovered mutant."""
    kinds = ("killed", "timeout", "survived", "uncovered", "annotation", "incompetent")
    count = {kind: outcomes.count(kind) for kind in kinds}
    count["killed"] += count["timeout"]
    tested = count["killed"] + count["survived"] + count["uncovered"]
    drawn = f"{len(chosen)} of {listed} drawn, seed {seed}" if seed is not None else f"all {listed}"
    print(
        f"{module}: {count['killed']} killed of {tested} mutants tested ({drawn}; "
        f"{count['timeout']} of the kills by timeout, {count['annotation']} in annotations, "
        f"{count['incompetent']} incompetent)"
    )
    if tested:
        print(f"score: {100.0 * count['killed'] / tested:.1f} %")
    for mutation, result in zip(chosen, outcomes, strict=True):
        if result in ("survived", "uncovered"):
            line = int(mutation["start_pos"][0])  # type: ignore[index]
            print(
                f"{result}: {mutation['operator_name']} #{mutation['occurrence']} line {line} "
                f"in {mutation['definition_name']}: "
                f"{lines[line - 1].strip()}"
            )


if __name__ == "__main__":
    main()
