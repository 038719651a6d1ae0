"""`python -m tests.verify DIR`: the verification table of a generated folder
(tests/verification.py, then its MuJoCo models: tests/simulate.py check_models), as
`make generate` prints it. Exit 1 if a check fails."""

import sys
from pathlib import Path

from tests.simulate import WithModels
from tests.verification import verify

if __name__ == "__main__":
    folder = sys.argv[1] if len(sys.argv) > 1 else "generated"
    ok = WithModels(verify)(folder) if (Path(folder) / "mujoco" / "leg.xml").is_file() else verify(folder)
    sys.exit(0 if ok else 1)
