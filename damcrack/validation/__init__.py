"""Validation registry behind ``damcrack validate``: each case computes rows of
(computed, reference, tolerance, passed, source). Adding a case adds a test (tests/test_validation_quick.py)."""
from .registry import CASES, Row, case, run_cases, select_cases, to_markdown  # noqa: F401
from . import seepage_cases  # noqa: F401  (registers the cases)
from . import erosion_cases  # noqa: F401
from . import filters_cases  # noqa: F401
from . import fines_cases  # noqa: F401
from . import grains_cases  # noqa: F401
from . import dem_cases  # noqa: F401
