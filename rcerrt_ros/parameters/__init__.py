"""
The nodes' parameter tables (ROS-free): each node's parameters with defaults, units and ranges.

:data:`TABLES` holds one :class:`~rcerrt_ros.parameters.table.NodeTable` per node. The nodes
declare their parameters from them (:mod:`rcerrt_ros.nodes.parameters`), and
``config/<node>.yaml`` and the tables of ``docs/ros-interface.md`` are written from them
(:mod:`rcerrt_ros.parameters.files`).
"""

from rcerrt_ros.parameters.executor import EXECUTOR_TABLE, ExecutorParameters, NODE_DIFFERENCES
from rcerrt_ros.parameters.gripper_sim import GRIPPER_SIM_TABLE, GripperSimParameters
from rcerrt_ros.parameters.planner import PLANNER_TABLE, PlannerParameters
from rcerrt_ros.parameters.table import NodeTable, parameter, parameter_specs, ParameterSpec

#: The parameter table of each node, by node name.
TABLES: dict[str, NodeTable] = {table.node: table
                                for table in (PLANNER_TABLE, GRIPPER_SIM_TABLE, EXECUTOR_TABLE)}

__all__ = ['EXECUTOR_TABLE', 'ExecutorParameters', 'GRIPPER_SIM_TABLE', 'GripperSimParameters',
           'NODE_DIFFERENCES', 'NodeTable', 'parameter', 'parameter_specs', 'ParameterSpec',
           'PLANNER_TABLE', 'PlannerParameters', 'TABLES']
