"""The fast path of benchmarks/mutation.py: mutants applied in memory and tested in forked children.

Run by mutation.py inside its scratch clone (``python mutation_fork.py PLAN RESULTS``), never by
hand. The parent imports the package and collects the tests once; a baseline child runs them all
under coverage, recording which tests execute each line of the module and how long each takes.
Then each mutant is compiled from cosmic-ray's mutated source and, when the change lies inside a
function's body, applied by swapping that function's ``__code__`` (every reference to the function
sees it; a changed default or module constant is set in place too) in a forked child that runs,
``-x``, only the tests that execute the mutated line, those that have killed most mutants so far
first, hypothesis without shrinking. A changed constant is rebound too in every module of the
clone (the package and the tests) that imported it by name. A mutant the swap cannot express (a
class body, a function body that already ran while the package was imported or the tests
collected, such as a registry's instances: swapped in afterwards it would change nothing), and a
survivor whose constant was rebound elsewhere (a value derived from it there at import is not
recomputed), is returned as ``disk``: mutation.py tests it the slow way, on disk in a fresh
process.

Outcomes: ``killed`` (a test failed), ``survived`` (the covering tests pass), ``uncovered`` (no
test executes the line: survived without a run), ``annotation`` (the mutation is inside an
annotation, never evaluated under ``from __future__ import annotations``), ``incompetent`` (the
mutated source does not compile), ``timeout`` (a test ran longer than TIMEOUT_FACTOR times its
baseline plus TEST_GRACE, or all of them longer than TIMEOUT_FACTOR times theirs plus 10 s: a
mutant that loops, counted killed as cosmic-ray counts it) and ``disk``. A pytest error other than
a failure (an internal error, an interrupted session) in the fast path is also ``disk``.
"""

from __future__ import annotations

import ast
import importlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import types
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import coverage
import numpy as np
import pytest
from cosmic_ray.mutating import mutate_code
from cosmic_ray.plugins import get_operator

# the warnings plugin stays: a test may turn a warning into an error (filterwarnings("error"))
PYTEST = ["-x", "-q", "-p", "no:cacheprovider"]
COLLECT = ["--collect-only", "-q", "-p", "no:cacheprovider"]
#: a fast-path child may run this many times its tests' baseline duration (plus 10 s) before it
#: is stopped and its mutant counted a timeout (killed)
TIMEOUT_FACTOR = 5.0
#: s: one test may run TIMEOUT_FACTOR times its own baseline duration plus this long
TEST_GRACE = 2.0
#: a fast-path child's exit status when one of its tests outran its deadline
TIMED_OUT = 98
#: the coverage context of a module- or session-scoped fixture's set-up
SHARED = "shared fixture "


class Recorder:
    """A pytest plugin: per test, its duration and outcome, and coverage switched to its id.

    A fixture shared beyond one test (module or session scope) is set up once, inside the first
    test that asks for it; what it runs is recorded under the fixture and credited, by
    ``tests_of``, to every test that uses it, since each reads what it computed."""

    def __init__(self, cov: coverage.Coverage) -> None:
        self.cov = cov
        self.durations: dict[str, float] = {}
        self.failed: set[str] = set()
        self.fixtures: dict[str, set[str]] = {}  # test id -> the fixtures it uses
        self.contexts: list[str] = [""]  # the test, then the shared fixtures being set up in it

    @pytest.hookimpl(tryfirst=True)
    def pytest_runtest_setup(self, item: pytest.Item) -> None:
        self.contexts = [item.nodeid]
        self.fixtures[item.nodeid] = set(getattr(item, "fixturenames", ()))
        self.cov.switch_context(item.nodeid)

    @pytest.hookimpl(hookwrapper=True)
    def pytest_fixture_setup(self, fixturedef: Any, request: Any) -> Iterator[None]:
        shared = fixturedef.scope != "function"
        if shared:
            self.contexts.append(f"{SHARED}{fixturedef.baseid}::{fixturedef.argname}")
            self.cov.switch_context(self.contexts[-1])
        try:
            yield
        finally:
            if shared:
                self.contexts.pop()
                self.cov.switch_context(self.contexts[-1])

    def tests_of(self, contexts: Iterable[str]) -> list[str]:
        """The tests behind coverage contexts: a shared fixture's stand for every test using it."""
        tests = set()
        for context in contexts:
            if context.startswith(SHARED):
                where, _, name = context.removeprefix(SHARED).rpartition("::")
                tests |= {t for t, used in self.fixtures.items() if t.startswith(where) and name in used}
            elif context:
                tests.add(context)
        return sorted(tests)

    def pytest_runtest_logreport(self, report: pytest.TestReport) -> None:
        self.durations[report.nodeid] = self.durations.get(report.nodeid, 0.0) + report.duration
        if report.failed:
            self.failed.add(report.nodeid)


def use_temporary_folder(folder: Path) -> None:
    """This process's temporary files (``tempfile``'s default folder; the master's FMU extractions
    among them) under ``folder``: a forked child leaves by ``os._exit``, which runs no exit
    handler, so whoever waits for it removes the folder."""
    folder.mkdir(parents=True, exist_ok=True)
    tempfile.tempdir = str(folder)


def baseline(source: Path, args: list[str], scratch: Path) -> dict[str, Any]:
    """The unmutated tests under coverage, in a child: lines -> tests, durations, failures."""
    read, write = os.pipe()
    child = os.fork()
    if child == 0:
        os.close(read)
        use_temporary_folder(scratch.with_name(scratch.name + ".tmp"))  # removed with the clone
        cov = coverage.Coverage(data_file=None, include=[str(source)])
        recorder = Recorder(cov)
        cov.start()
        _silenced(lambda: pytest.main([*PYTEST[2:], "--basetemp", str(scratch), *args], plugins=[recorder]))
        cov.stop()
        lines = cov.get_data().contexts_by_lineno(str(source))
        found = {
            "lines": {str(k): recorder.tests_of(v) for k, v in lines.items()},
            "durations": recorder.durations,
            "failed": sorted(recorder.failed),
        }
        with os.fdopen(write, "w") as out:
            json.dump(found, out)
        os._exit(0)
    os.close(write)
    with os.fdopen(read) as handle:
        text = handle.read()
    os.waitpid(child, 0)
    return dict(json.loads(text))


def collection_lines(source: Path, args: list[str], scratch: Path) -> set[int]:
    """Lines of ``source`` that run while the tests are collected (the package's imports, class
    bodies, module-level calls, parametrize lists), measured in a fresh process: the baseline's
    per-test contexts start after them."""
    data = scratch / "collection.coverage"
    run = [sys.executable, "-m", "coverage", "run", f"--data-file={data}", f"--include={source}"]
    subprocess.run([*run, "-m", "pytest", *COLLECT, *args], check=True, capture_output=True)
    found = coverage.Coverage(data_file=str(data))
    found.load()
    return set(found.get_data().lines(str(source)) or [])


def _silenced(run: Any) -> Any:
    """``run()`` with this process's stdout and stderr sent to /dev/null, then restored."""
    saved = os.dup(1), os.dup(2)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    os.dup2(null, 2)
    try:
        return run()
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (null, *saved):
            os.close(fd)


def annotation_spans(tree: ast.AST) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """Where the module's annotations are: (start, end) as (line, column)."""
    nodes: list[ast.expr] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.arg) and node.annotation is not None:
            nodes.append(node.annotation)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.returns is not None:
            nodes.append(node.returns)
        elif isinstance(node, ast.AnnAssign):
            nodes.append(node.annotation)
    return [((n.lineno, n.col_offset), (n.end_lineno or n.lineno, n.end_col_offset or 0)) for n in nodes]


def _codes(code: types.CodeType) -> Iterator[types.CodeType]:
    """``code`` and every code object nested in it."""
    yield code
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            yield from _codes(const)


def _shallow(code: types.CodeType) -> tuple[object, ...]:
    """A code object's own instructions, constants and names, its nested code by name only
    (so a function differs when its body does, its module only when the module's own code does)."""
    consts = tuple(("code", c.co_qualname) if isinstance(c, types.CodeType) else c for c in code.co_consts)
    return code.co_code, consts, code.co_names


def changed_functions(original: types.CodeType, mutated: types.CodeType) -> tuple[set[str], bool] | None:
    """The qualified names of the outermost functions whose bodies the mutation changed, and
    whether the module's own code changed too (a default, a constant, an expression computing
    one); None when a class body changed or code was added or removed."""
    before = {c.co_qualname: _shallow(c) for c in _codes(original)}
    after = {c.co_qualname: c for c in _codes(mutated)}
    if set(before) != set(after):
        return None
    differing = {name for name, code in after.items() if _shallow(code) != before[name]}
    classes = {c.co_qualname for c in _codes(original) if not c.co_flags & 0x02} - {"<module>"}
    if not differing or differing & classes:
        return None
    functions = {name.split(".<locals>.")[0] for name in differing - {"<module>"}}
    return functions, "<module>" in differing


def live_functions(namespace: dict[str, object], module: str) -> dict[str, types.FunctionType]:
    """The functions and methods a module's namespace defines, by qualified name (properties,
    static and class methods and cached functions unwrapped)."""
    found: dict[str, types.FunctionType] = {}

    def visit(value: object, depth: int) -> None:
        for inner in (getattr(value, "fget", None), getattr(value, "fset", None)):
            if inner is not None:
                visit(inner, depth)
        value = getattr(value, "__func__", value)
        value = getattr(value, "__wrapped__", value)
        if isinstance(value, types.FunctionType) and value.__module__ == module:
            found.setdefault(value.__code__.co_qualname, value)
        elif isinstance(value, type) and value.__module__ == module and depth < 3:
            for member in vars(value).values():
                visit(member, depth + 1)

    for value in namespace.values():
        visit(value, 0)
    return found


Swaps = list[tuple[types.FunctionType, types.CodeType]]


def code_swaps(module: types.ModuleType, names: set[str], mutated: types.CodeType) -> Swaps | None:
    """The swaps that put the mutated bodies of ``names`` into the live functions, or None when
    a function is not reachable from the module or its closure's shape changed."""
    codes = {c.co_qualname: c for c in _codes(mutated)}
    live = live_functions(vars(module), module.__name__)
    swaps = []
    for name in names:
        function = live.get(name)
        if function is None or len(codes[name].co_freevars) != len(function.__code__.co_freevars):
            return None
        swaps.append((function, codes[name]))
    return swaps


def module_changes(
    module: types.ModuleType, mutated: types.CodeType
) -> tuple[dict[str, object], bool] | None:
    """Run the mutated module in a namespace of its own (in the child) and make the live module
    match it: every function's defaults, and the module's changed constants, set in place, and
    rebound under the same name in every other module of the clone that imported them (``from x
    import C``: the package's modules and the tests'). Returns the changed constants and whether
    any was rebound elsewhere; None when a class came out different (``frozen=True`` flipped: its
    dataclass parameters), a function or class of the module came out as another kind of object (a
    decorator changed), or a changed value is not plain data (numbers, strings, arrays and
    containers of them: an instance would be of the mutated module's own copy of its class). A
    value another module derived from a constant while it was imported is not recomputed, so a
    rebound mutant that survives is tested on disk as well (:func:`start`)."""
    namespace: dict[str, object] = {"__name__": module.__name__, "__package__": module.__package__}
    namespace["__file__"] = module.__file__
    exec(mutated, namespace)  # noqa: S102 — the mutant under test, in the forked child
    live, new = vars(module), live_functions(namespace, module.__name__)
    for name, function in live_functions(live, module.__name__).items():
        if name in new:
            function.__defaults__ = new[name].__defaults__
            function.__kwdefaults__ = new[name].__kwdefaults__
    changed = {
        key: value
        for key, value in namespace.items()
        if key in live
        and not callable(value)
        and not isinstance(value, types.ModuleType)
        and value is not live[key]
        and _differs(value, live[key])
    }
    if any(
        _class_shape(namespace[key]) != _class_shape(value)
        for key, value in live.items()
        if isinstance(value, type) and isinstance(namespace.get(key), type)
    ):
        return None
    if any(callable(value) and type(namespace.get(key)) is not type(value) for key, value in live.items()):
        return None
    if not all(_plain(value) for value in changed.values()):
        return None
    here = Path.cwd()  # the clone: the package and the tests
    others = [
        vars(other)
        for other in list(sys.modules.values())
        if isinstance(other, types.ModuleType)
        and other is not module
        and Path(getattr(other, "__file__", None) or "/").resolve().is_relative_to(here)
    ]
    rebound = False
    for other in others:
        for key in changed:
            if other.get(key) is live[key]:
                other[key] = changed[key]
                rebound = True
    return changed, rebound


def _plain(value: object) -> bool:
    """Whether ``value`` is plain data: a number, a string, an array, or a container of them."""
    if isinstance(value, (int, float, complex, str, bytes, type(None), np.ndarray)):
        return True
    if isinstance(value, (tuple, list, set, frozenset)):
        return all(_plain(item) for item in value)
    if isinstance(value, dict):
        return all(_plain(key) and _plain(item) for key, item in value.items())
    return False


def _class_shape(cls: type) -> tuple[object, ...]:
    """What a module-level mutation can change in a class: its members' names and its dataclass
    parameters."""
    return tuple(sorted(vars(cls))), repr(getattr(cls, "__dataclass_params__", None))


def _differs(a: object, b: object) -> bool:
    """Whether two constants differ (arrays compared element by element)."""
    try:
        return bool(a != b)
    except (ValueError, TypeError):
        return True


@dataclass
class Job:
    """One mutant for the fast path: the bodies to swap in, the mutated module code when its
    defaults or constants changed, the tests that run the mutated line and how long they may take."""

    index: int
    swaps: Swaps
    module_code: types.CodeType | None
    tests: list[str]
    timeout: float


def first_failure(scratch: Path, job: Job) -> Path:
    """Where a job's child writes the id of its first failing test."""
    return scratch / f"mutant{job.index}.failed"


def temporary_folder(scratch: Path, job: Job) -> Path:
    """Where a job's child makes its temporary files (:func:`use_temporary_folder`)."""
    return scratch / f"mutant{job.index}.tmp"


class FirstFailure:
    """A pytest plugin: the id of the first test that fails, written to ``path``."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def pytest_runtest_logreport(self, report: pytest.TestReport) -> None:
        if report.failed and not self.path.exists():
            self.path.write_text(report.nodeid)


class Deadline:
    """A pytest plugin: a test that runs (set-up, call and tear-down) TIMEOUT_FACTOR times its
    baseline duration plus TEST_GRACE s is stopped, the child leaving with TIMED_OUT and the test
    noted as the first failure.  A mutant that makes one test loop, or halve without end, is then
    stopped after that test's own limit rather than after the limit of all its tests together."""

    def __init__(self, durations: dict[str, float], failure: Path) -> None:
        self.durations, self.failure = durations, failure

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_protocol(self, item: pytest.Item, nextitem: pytest.Item | None) -> Iterator[None]:
        def stop(signum: int, frame: types.FrameType | None) -> None:
            if not self.failure.exists():
                self.failure.write_text(item.nodeid)
            os._exit(TIMED_OUT)

        baseline = self.durations.get(item.nodeid)
        if baseline is not None:  # every test a job runs ran in the baseline
            signal.signal(signal.SIGALRM, stop)
            signal.setitimer(signal.ITIMER_REAL, TEST_GRACE + TIMEOUT_FACTOR * baseline)
        try:
            yield
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0.0)


def start(
    job: Job, tests: list[str], durations: dict[str, float], module: types.ModuleType, scratch: Path
) -> int:
    """Fork a child that makes the job's changes and runs ``tests`` in that order, each within
    its deadline (:class:`Deadline`, from its baseline ``durations``), in ``scratch``/mutant<index>,
    noting the first failure beside it (:func:`first_failure`); its exit status is pytest's (99:
    the change cannot be made in memory, or it survived with a constant rebound in another module;
    TIMED_OUT: a test outran its deadline)."""
    child = os.fork()
    if child == 0:
        use_temporary_folder(temporary_folder(scratch, job))
        rebound = False
        if job.module_code is not None:
            try:
                found = module_changes(module, job.module_code)
            except Exception:  # the mutated module fails at import: killed, as on disk
                os._exit(1)
            if found is None:
                os._exit(99)
            changed, rebound = found
            vars(module).update(changed)
        for function, code in job.swaps:
            function.__code__ = code
        plugins = [
            FirstFailure(first_failure(scratch, job)),
            Deadline(durations, first_failure(scratch, job)),
        ]
        work = scratch / f"mutant{job.index}"
        status = _silenced(lambda: pytest.main([*PYTEST, "--basetemp", str(work), *tests], plugins=plugins))
        os._exit(99 if rebound and status == 0 else int(status))
    return child


def kill_order(tests: list[str], kills: dict[str, int], durations: dict[str, float]) -> list[str]:
    """``tests``, those that have killed most mutants first, then the fastest."""
    return sorted(tests, key=lambda t: (-kills.get(t, 0), durations.get(t, 0.0)))


def run_jobs(
    jobs: list[Job],
    durations: dict[str, float],
    kills: dict[str, int],
    module: types.ModuleType,
    scratch: Path,
    parallel: int,
) -> Iterator[tuple[int, str]]:
    """``(index, killed | survived | timeout | disk)`` for each job, ``parallel`` children at a
    time, each running its tests in :func:`kill_order`; ``kills`` (test id -> mutants it killed)
    is counted up as they end."""
    waiting = list(reversed(jobs))
    running: dict[int, tuple[Job, float]] = {}
    while waiting or running:
        while waiting and len(running) < parallel:
            job = waiting.pop()
            tests = kill_order(job.tests, kills, durations)
            child = start(job, tests, durations, module, scratch)
            running[child] = (job, time.monotonic() + job.timeout)
        time.sleep(0.01)
        for child, (job, deadline) in list(running.items()):
            done, status = os.waitpid(child, os.WNOHANG)
            if done:
                del running[child]
                shutil.rmtree(temporary_folder(scratch, job), ignore_errors=True)
                failure = first_failure(scratch, job)
                if failure.exists():
                    kills[failure.read_text()] = kills.get(failure.read_text(), 0) + 1
                code = os.waitstatus_to_exitcode(status)
                # other codes: pytest's own error, a signal (negative), 99: not in memory
                if code not in (0, 1, TIMED_OUT):
                    print(f"mutant {job.index}: its child ended with status {code}", flush=True)
                yield job.index, {0: "survived", 1: "killed", TIMED_OUT: "timeout"}.get(code, "disk")
            elif time.monotonic() > deadline:
                os.kill(child, signal.SIGKILL)
                os.waitpid(child, 0)
                del running[child]
                shutil.rmtree(temporary_folder(scratch, job), ignore_errors=True)
                yield job.index, "timeout"


def main() -> None:
    plan = json.loads(Path(sys.argv[1]).read_text())
    source = Path(plan["module_path"]).resolve()
    parts = source.relative_to(Path("src").resolve()).with_suffix("").parts
    # a package's __init__.py is the package itself: importing "pkg.__init__" would load a second
    # copy, whose mutated functions nothing calls
    name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
    module = importlib.import_module(name)
    text = source.read_text()
    original = compile(text, str(source), "exec")
    future = "from __future__ import annotations" in text
    spans = annotation_spans(ast.parse(text)) if future else []
    scratch = Path(sys.argv[1]).resolve().parent / "mutation_fork"  # removed with the clone
    scratch.mkdir(exist_ok=True)
    args = plan["pytest"]
    # import the tests once in this process, so that every child starts collected; with
    # benchmarks/mutation_order.py loaded, whose no-shrinking profile is in force before the test
    # modules are imported (a test's own @settings takes the profile current at its import)
    _silenced(lambda: pytest.main([*COLLECT, "-p", "mutation_order", *args]))
    began = time.monotonic()
    found = baseline(source, args, scratch / "baseline")
    found["collection"] = collection_lines(source, args, scratch)
    print(f"baseline: {len(found['durations'])} tests, {time.monotonic() - began:.0f} s", flush=True)
    failed = set(found["failed"])
    durations = found["durations"]
    outcomes: dict[int, str] = {}
    jobs = []
    for index, mutation in enumerate(plan["mutants"]):
        job = prepare(index, mutation, module, text, original, spans, found)
        if isinstance(job, Job):
            jobs.append(job)
        else:
            outcomes[index] = job
    kills: dict[str, int] = {}
    for index, outcome in run_jobs(jobs, durations, kills, module, scratch, plan["parallel"]):
        outcomes[index] = outcome
        mutation = plan["mutants"][index]
        print(
            f"{len(outcomes)}/{len(plan['mutants'])} {outcome}: line {mutation['start_pos'][0]} "
            f"{mutation['operator_name']} #{mutation['occurrence']}, {time.monotonic() - began:.0f} s",
            flush=True,
        )
    results = [{**m, "outcome": outcomes[i]} for i, m in enumerate(plan["mutants"])]
    order = kill_order(sorted(set(durations) - failed), kills, durations)
    Path(sys.argv[2]).write_text(
        json.dumps(
            {
                "baseline_failed": sorted(failed),
                "baseline_seconds": sum(durations.values()),
                "mutants": results,
                "kill_order": order,
            }
        )
    )


def prepare(
    index: int,
    mutation: dict[str, Any],
    module: types.ModuleType,
    text: str,
    original: types.CodeType,
    spans: list[tuple[tuple[int, int], tuple[int, int]]],
    found: dict[str, Any],
) -> Job | str:
    """The mutant's fast-path job, or its outcome when it needs no run (``incompetent``,
    ``annotation``, ``uncovered``) or cannot be run in memory (``disk``).  ``found`` is the
    baseline: the tests that run each line, their durations, the failing tests and the collection's
    lines."""
    begin, end = tuple(mutation["start_pos"]), tuple(mutation["end_pos"])
    if mutation["operator_name"] == "core/RemoveDecorator":
        return "disk"  # the live object stays decorated; a decorator may return a plain function
    mutated_text = mutate_code(text, get_operator(mutation["operator_name"])(), mutation["occurrence"])
    if mutated_text is None:
        return "incompetent"
    if any(lo <= begin and end <= hi for lo, hi in spans):
        return "annotation"
    try:
        mutated = compile(mutated_text, str(module.__file__), "exec")
    except SyntaxError:
        return "incompetent"
    change = changed_functions(original, mutated)
    swaps = code_swaps(module, change[0], mutated) if change else None
    if swaps is None or change is None:
        return "disk"
    module_code = mutated if change[1] else None
    lines, mutated_lines = found["lines"], range(begin[0], end[0] + 1)
    if module_code is None and not found["collection"].isdisjoint(mutated_lines):
        return "disk"  # a body that ran before the tests: its effect is fixed at import
    if module_code is None:
        covering = {t for line in mutated_lines for t in lines.get(str(line), [])}
    else:  # a default or a constant: every test that runs the module
        covering = {t for tests in lines.values() for t in tests}
    tests = sorted(covering - set(found["failed"]))
    if not tests:
        # a constant of a module whose functions no test runs (a table other modules read) may
        # still decide the tests: on disk, against every one of them
        return "uncovered" if module_code is None else "disk"
    timeout = 10.0 + TIMEOUT_FACTOR * sum(found["durations"].get(t, 0.0) for t in tests)
    return Job(index, swaps, module_code, tests, timeout)


if __name__ == "__main__":
    main()
