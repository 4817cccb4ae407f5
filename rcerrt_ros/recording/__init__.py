"""
Recording runs as MCAP files that Foxglove and ``ros2 bag`` open without this package.

* :mod:`~rcerrt_ros.recording.schema`: the ROS 2 message definitions used as schemas.
* :mod:`~rcerrt_ros.recording.writer`: :class:`McapRecorder`, an MCAP file of CDR messages.
* :mod:`~rcerrt_ros.recording.topics`: the topics of a run, and :class:`LiveRecorder` for DDS.
* :mod:`~rcerrt_ros.recording.from_trace`: the same topics rebuilt from an in-process execution.

See ``docs/recording.md``.
"""
