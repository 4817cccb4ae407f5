"""
Typed exceptions of rcerrt_ros.

Every error the library raises on purpose derives from :class:`RcerrtError`, so callers (the CLI,
the nodes) can turn them into exit codes or service error codes without catching unrelated bugs.
"""


class RcerrtError(Exception):
    """Base class of all errors raised on purpose by rcerrt_ros."""


class ScenarioError(RcerrtError):
    """
    A scenario file or mapping is invalid.

    Attributes:
        source: The file (or ``<mapping>``) the scenario came from.
        key: Dotted path of the offending key, e.g. ``world.bodies[2].box.size``.
        reason: What is wrong with it.
    """

    def __init__(self, source: str, key: str, reason: str) -> None:
        self.source = source
        self.key = key
        self.reason = reason
        super().__init__(f'{source}: {key}: {reason}')


class UnknownScenarioError(ScenarioError):
    """
    A scenario given by a name that is neither a YAML file nor a shipped scenario.

    Its message is :func:`~rcerrt_ros.planning.scenario.unknown_scenario_message`, the same text
    a ComputePlan request with an unknown scenario gets.

    Attributes:
        name: The name (or path) given.
    """

    def __init__(self, name: str, message: str) -> None:
        self.name = name
        self.source = name
        self.key = 'scenario'
        self.reason = message
        RcerrtError.__init__(self, f'scenario: {message}')


class GeometryError(RcerrtError):
    """A polygon is malformed (open, degenerate, self-intersecting or not convex)."""


class ProblemError(RcerrtError):
    """
    A planning problem is invalid (bad start belief, goal or options).

    Attributes:
        field: Name of the offending field, e.g. ``start.std.theta``.
        reason: What is wrong with it.
        code: The name of the ComputePlan error constant it maps to (``INVALID_REQUEST``,
            ``INVALID_START``, ``INVALID_GOAL``, ``UNKNOWN_PLANNER``, ``UNKNOWN_SCENARIO``).
    """

    def __init__(self, field: str, message: str, code: str = 'INVALID_REQUEST') -> None:
        self.field = field
        self.reason = message
        self.code = code
        super().__init__(f'{field}: {message}')

    def __reduce__(self) -> tuple:
        """
        Pickle by the constructor's arguments.

        A planner that failed in a worker process carries one.
        """
        return type(self), (self.field, self.reason, self.code)


class PlanFormatError(RcerrtError):
    """A serialised plan (JSON) does not follow the documented schema."""


class ExecutionError(RcerrtError):
    """Executing a plan failed (no matching branch, stale sensors, ...)."""


class CommanderError(RcerrtError):
    """A planner or executor server did not appear or did not answer the commander."""
