"""Mutation testing with cosmic-ray: each mutant of a module against the tests that cover it.

Run:  pip install -e '.[mutation]'
      python benchmarks/mutation.py src/servo_energy/regeneration.py \\
          --pytest "tests/test_piecewise.py -k 'not slow'" [--sample N] [--seed S] [--json out.json]

Not in CI.  The repository is cloned to a scratch folder and the mutants are listed by
``cosmic-ray init`` (every operator cosmic-ray has); ``--sample N`` draws N of them at random.
Each is then tested two ways (benchmarks/mutation_fork.py):

- fast, for a change inside a function's body, a default or a module constant (most mutants):
  the mutated body swapped into the live function in a forked child that runs only the tests
  that execute the mutated line (from a baseline coverage run), those that have killed most
  mutants so far first, then the fastest, stopping at the first failure;
- on disk, for the rest (class bodies, constants imported elsewhere, a pytest error):
  ``cosmic-ray mutate-and-test`` writes the mutant into the clone and runs all the given tests in
  a fresh process.

Killed when a test fails or times out (a loop), survived when the tests pass, uncovered when no
test executes the line, incompetent when the mutant does not compile; mutations inside
annotations are counted apart (never evaluated under ``from __future__ import annotations``).
Tests that run the package in a subprocess (the CLI, the FMUs) see the mutant only on disk, so
give the fast path in-process tests.  Prints the score and one line per survivor (operator, line,
function, the mutated line) for docs/testing.md, where each survivor gets its reason.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PYTEST = "-x -q -p no:cacheprovider -p no:warnings"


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


def outcome(work: Path, mutation: dict[str, object], test_command: str) -> str:
    """``killed``, ``survived`` or ``incompetent``: one mutant applied, tested and reverted."""
    done = subprocess.run(
        [
            "cosmic-ray",
            "mutate-and-test",
            str(mutation["module_path"]),
            str(mutation["operator_name"]),
            str(mutation["occurrence"]),
            test_command,
        ],
        cwd=work,
        capture_output=True,
        text=True,
        check=False,
    )
    result = json.loads(done.stdout.strip().splitlines()[-1])
    if result.get("worker_outcome") != "normal":
        return "incompetent" if result.get("worker_outcome") in ("exception", "no-test") else "killed"
    return "survived" if result.get("test_outcome") == "survived" else "killed"


def fast_outcomes(
    work: Path, module: str, test_args: list[str], chosen: list[dict[str, object]], parallel: int
) -> list[str]:
    """Each mutant's outcome on the fast path (benchmarks/mutation_fork.py, run in the clone)."""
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
    return [str(m["outcome"]) for m in found["mutants"]]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("module", help="the module to mutate, e.g. src/servo_energy/regeneration.py")
    parser.add_argument(
        "--pytest", required=True, help='the tests to run, as pytest arguments: "FILES [-k EXPR]"'
    )
    parser.add_argument("--sample", type=int, help="test N mutants drawn at random (default: all)")
    parser.add_argument("--seed", type=int, default=1, help="the draw's seed")
    parser.add_argument(
        "--lines", help="only the mutants on these lines, e.g. 233,285 (check that a new test kills them)"
    )
    parser.add_argument("--parallel", type=int, default=2, help="fast-path children at a time (default 2)")
    parser.add_argument(
        "--json", type=Path, help="write every mutant and its outcome here, updated as each disk run ends"
    )
    args = parser.parse_args()
    if shutil.which("cosmic-ray") is None:
        sys.exit("mutation.py: cosmic-ray is not installed: pip install -e '.[mutation]'")
    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="servo_energy_mutation_") as scratch:
        work = Path(scratch) / "repo"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(work)], check=True)
        command = f"env CI=true PYTHONPATH={work / 'src'} {sys.executable} -m pytest {PYTEST} {args.pytest}"
        found = mutants(work, args.module, command)
        found.sort(key=lambda m: (m["start_pos"], m["operator_name"], m["occurrence"]))  # type: ignore[arg-type]
        if args.lines:
            wanted = {int(line) for line in args.lines.split(",")}
            found = [m for m in found if m["start_pos"][0] in wanted]  # type: ignore[index]
        chosen = (
            found
            if args.sample is None
            else random.Random(args.seed).sample(found, min(args.sample, len(found)))
        )
        outcomes = fast_outcomes(work, args.module, shlex.split(args.pytest), chosen, args.parallel)
        save(args.json, chosen, outcomes)
        on_disk = [index for index, o in enumerate(outcomes) if o == "disk"]
        for done, index in enumerate(on_disk, start=1):
            outcomes[index] = outcome(work, chosen[index], command)
            save(args.json, chosen, outcomes)
            line = chosen[index]["start_pos"][0]  # type: ignore[index]
            print(
                f"disk {done}/{len(on_disk)}: line {line} {chosen[index]['operator_name']}: "
                f"{outcomes[index]}",
                flush=True,
            )
        lines = (work / args.module).read_text().splitlines()
    report(args.module, len(found), args.seed if args.sample else None, chosen, outcomes, lines)
    print(f"{len(on_disk)} mutants tested on disk; {time.monotonic() - started:.0f} s in all")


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
                f"{result}: {mutation['operator_name']} line {line} in {mutation['definition_name']}: "
                f"{lines[line - 1].strip()}"
            )


if __name__ == "__main__":
    main()
