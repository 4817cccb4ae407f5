"""``python -m rcerrt_ros``: the ROS-free command line (see :mod:`rcerrt_ros.cli`)."""

import sys

from rcerrt_ros.cli import main

sys.exit(main())
