"""Plan execution: mapping fingertip wrenches to contact events (ROS-free)."""

from rcerrt_ros.execution.events import ContactEvent, ContactEventDetector, SensedContacts

__all__ = ['ContactEvent', 'ContactEventDetector', 'SensedContacts']
