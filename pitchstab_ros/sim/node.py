"""Old module name of the ``pitchstab_sim`` CLI (now :mod:`.cli`; the node is :mod:`.publisher`)."""

import sys

from .cli import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(main())
