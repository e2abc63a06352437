"""Shared pytest set-up.

Hypothesis runs derandomized under CI (``CI`` set in the environment), so a CI run is
reproducible; locally it explores new examples on every run.
"""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
