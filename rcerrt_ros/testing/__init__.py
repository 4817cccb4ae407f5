"""
Helpers for tests and benchmarks: of the installed nodes over DDS, and of the core.

:mod:`~rcerrt_ros.testing.ros_harness` starts node processes, waits with bounded retries and
picks a free DDS domain, for this package's tests (``test/``) and node benchmarks
(``benchmarks/``); it needs rclpy. :mod:`~rcerrt_ros.testing.contact_rows` makes random contact
rows for the projection's tests and benchmarks, without ROS.
"""
