import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("PYTHONHASHSEED", "0")


@pytest.fixture(scope="session")
def generated():
    return ROOT / "generated"


@pytest.fixture(scope="session")
def checker(generated):
    from tests.checks import Checker
    return Checker(generated)
