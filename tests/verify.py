"""`python -m tests.verify DIR`: the verification summary printed by `make generate`."""

import sys

from tests.checks import summary

if __name__ == "__main__":
    sys.exit(0 if summary(sys.argv[1] if len(sys.argv) > 1 else "generated") else 1)
