"""
Helpers for tests and benchmarks that drive the installed nodes over DDS.

:mod:`~rcerrt_ros.testing.ros_harness` starts node processes, waits with bounded retries and
picks a free DDS domain, for this package's tests (``test/``) and node benchmarks
(``benchmarks/``); it needs rclpy.
"""
