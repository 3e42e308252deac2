"""Project-wide pytest set-up.

Hypothesis: no per-example deadline (the CI machine has 2 cores and runs QEMU beside the tests, so timing
says nothing about correctness); `ci` profile (CI=true) derandomised, so that a CI run is reproducible.
"""

import os

from hypothesis import HealthCheck, settings

settings.register_profile("default", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile(
    "ci", deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow], print_blob=True
)
settings.load_profile("ci" if os.environ.get("CI") else "default")
