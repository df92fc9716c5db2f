"""The checker engines the tests run: both by default.

`HINTBENCH_TEST_ENGINES=exact` (tools/mutation.sh sets it) skips the z3 engine, which is not
under mutation and is the slowest part of every checker test: a mutant of the shared code is
still caught by the exact engine against the independent reference.
"""

from __future__ import annotations

import os

ENGINES = tuple(e for e in os.environ.get("HINTBENCH_TEST_ENGINES", "exact,z3").split(",") if e)
