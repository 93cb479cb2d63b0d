"""A pytest plugin for benchmarks/mutation.py: a mutant's tests in the order most likely to kill it.

Loaded with ``-p mutation_order`` (benchmarks/ on PYTHONPATH).  ``MUTATION_ORDER`` names a JSON
list of test ids, the tests that killed most mutants on the fast path first; the collected tests
are run in that order (tests it does not list last, in their own order), so that ``-x`` stops a
mutant at the test likeliest to fail.  Hypothesis does not shrink or explain a failure: a failure
is all a mutant needs.  The process's address space is limited to MEMORY_LIMIT: a mutant that
allocates without end fails with MemoryError (killed) instead of the kernel ending whatever
process it picks.
"""

from __future__ import annotations

import json
import os
import resource
from pathlib import Path

import hypothesis
import pytest

#: bytes of address space per test process (two run at a time; the machine has 24 GiB)
MEMORY_LIMIT = 10 * 2**30


def no_shrinking() -> None:
    """Hypothesis's current profile without shrinking."""
    current = hypothesis.settings()
    phases = [p for p in current.phases if p not in (hypothesis.Phase.shrink, hypothesis.Phase.explain)]
    hypothesis.settings.register_profile("mutant", parent=current, phases=phases, report_multiple_bugs=False)
    hypothesis.settings.load_profile("mutant")


def pytest_configure(config: pytest.Config) -> None:
    no_shrinking()  # after the test suite's conftest has loaded its profile
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))  # inherited by forks


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    order = os.environ.get("MUTATION_ORDER")
    if order:
        rank = {test: k for k, test in enumerate(json.loads(Path(order).read_text()))}
        items.sort(key=lambda item: rank.get(item.nodeid, len(rank)))
