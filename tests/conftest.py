"""Settings of the whole test run.

* One BLAS thread per process. The default run is two xdist workers, and the tests start servers, job worker
  processes and Dask workers of their own, all on 2 cores: OpenBLAS's extra threads only wait for one another
  there (a diagnosis of the steer-damping study took 37 s with OpenBLAS's default threads and 11.7 s with one,
  on the shared 2-core machine). pytest imports this file before any test module imports numpy, and the xdist
  workers and every subprocess a test starts inherit the environment; a variable set in the shell wins.
* The tests of a module that share a module-scoped fixture (a Monte-Carlo study, a server, a Dask cluster) run
  on one xdist worker, so that the fixture is made once, not once on each worker.
* The longest tests of the slow set start first (``LONGEST_FIRST``), so that the two workers finish together
  instead of one of them running a regeneration check alone at the end. Only the order changes.
"""

import os

import pytest

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


#: Node id prefixes of the slow set's longest tests, longest first (CPU seconds measured 2026-12-15 on the
#: shared 2-core machine: 347, 236, 209, 158 + 89, 108 and 99 s; the next ones take about a minute).
LONGEST_FIRST = (
    "tests/core/effects/test_generated_sharp71.py::test_regenerating_the_module_reproduces_the_committed_one",
    "tests/core/fitting/test_eq9_crlb.py::test_large_study_within_1p1_crlb",
    "tests/core/models/test_ttw16.py::test_generated_module_is_reproducible",
    "tests/core/fitting/test_eq9_coverage.py::test_realistic_logs_95_percent_intervals_200_seeds",
    "tests/core/validation/test_studies.py::test_generator_reproduces_the_shipped_logs[multibody_truth]",
    "tests/app/api/routes/test_api_validation_studies.py::test_study_end_to_end_full_diagnosis"
    "[hidden_steering_coulomb_friction]",
)


def _rank(item) -> int:
    return next((k for k, prefix in enumerate(LONGEST_FIRST) if item.nodeid.startswith(prefix)), len(LONGEST_FIRST))


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config, items):
    items.sort(key=_rank)     # stable: every other test keeps its place
    for item in items:
        if item.get_closest_marker("xdist_group") is not None:   # grouped already (the browser tests)
            continue
        info = getattr(item, "_fixtureinfo", None)
        defs = info.name2fixturedefs.values() if info is not None else ()
        if any(fd[-1].scope in ("module", "class") for fd in defs if fd):
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))
