"""``python -m aocs <subcommand>``: the ``aocs`` command (:mod:`aocs.cli`)."""

import sys

from aocs.cli import main

if __name__ == "__main__":
    sys.exit(main())
