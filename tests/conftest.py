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


@pytest.fixture(scope="session")
def default_model():
    """The derivation of the default geometry (derive.model.build_model): its programs
    serve every leg of the default layout (derive.mjcf.render's ``geometry``)."""
    from derive import geometry, model
    return model.build_model(geometry.load(ROOT / "geometry" / "default.toml"))
