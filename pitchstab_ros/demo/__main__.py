"""``python -m pitchstab_ros.demo``: the same as ``pitchstab_demo``."""

import sys

from .cli import main

sys.exit(main())
