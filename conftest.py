"""Repository-wide pytest settings (every test directory: tests/ and src/*/test/).

Hypothesis runs derandomized: the property tests draw the same examples on every run, so `make test` (CI)
cannot pass or fail by the luck of a draw, and its large-input health check is off (the converters are fed
arrays of up to 1000 elements on purpose). Run `pytest --hypothesis-seed=N` or `--hypothesis-profile=random`
to explore other examples.
"""

from __future__ import annotations

from hypothesis import HealthCheck, settings

settings.register_profile("biped", derandomize=True, deadline=None,
                          suppress_health_check=[HealthCheck.data_too_large, HealthCheck.too_slow])
settings.register_profile("random", deadline=None,
                          suppress_health_check=[HealthCheck.data_too_large, HealthCheck.too_slow])
settings.load_profile("biped")
