"""pytest configuration of the smadrive Python tests (helpers live in smadrive_testing.py)."""

from __future__ import annotations

from hypothesis import settings

# No example database: runs stay reproducible from the seed and leave no .hypothesis/ behind.
settings.register_profile("smadrive", database=None)
settings.load_profile("smadrive")
