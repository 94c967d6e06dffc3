"""Test-wide settings.

Under ``CI`` (set by CI's runner, and by ``CI=true bash .ci/run`` locally) hypothesis draws its
examples from a fixed seed: a property test then gives the same verdict on every run of the same
code, so a red CI always points at a change, never at a lucky draw. Local runs keep random
draws (and hypothesis' example database), which is where new counterexamples are found; a
failure found there prints its seed and example, and becomes an ``@example`` or a fix.
"""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
