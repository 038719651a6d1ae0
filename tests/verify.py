"""`python -m tests.verify DIR`: the verification table of a generated folder
(tests/verification.py), as `make generate` prints it. Exit 1 if a check fails."""

import sys

from tests.verification import verify

if __name__ == "__main__":
    sys.exit(0 if verify(sys.argv[1] if len(sys.argv) > 1 else "generated") else 1)
