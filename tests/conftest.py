"""pytest configuration: hypothesis profiles for the property-based campaigns.

Profiles
--------
``ci`` (default)
    Derandomized (the same examples every run, so CI is reproducible), no deadline (the first
    example pays for imports and BLAS warm-up), few examples so that the whole suite stays
    within its time budget.
``dev``
    Derandomized off and many more examples, for a local hunt:
    ``HYPOTHESIS_PROFILE=dev pytest tests/test_properties.py``.
"""

from __future__ import annotations

import os
import sys

# One BLAS thread: the suite solves thousands of small (n ≤ 30) problems, for which OpenBLAS's thread hand-off
# costs far more than the arithmetic (measured on the 2-core CI machine under load: a small LAPACK call took
# ~20 ms instead of ~20 µs). Must be set before numpy is first imported; a user's explicit setting wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from hypothesis import HealthCheck, settings

# the test modules import the shared strategies as ``from strategies import ...``; make that work
# whether or not tests/ is a package (rootdir/package-relative import modes)
_HERE = os.path.dirname(os.path.abspath(__file__))
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)

settings.register_profile(
    "ci",
    derandomize=True,
    deadline=None,
    max_examples=20,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    print_blob=True,
)
settings.register_profile(
    "dev",
    derandomize=False,
    deadline=None,
    max_examples=300,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    print_blob=True,
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
