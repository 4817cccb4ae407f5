"""
Random ComputePlan requests to the running planner node over DDS (hypothesis).

Every request must get a response with one of the documented error codes, an error_msg when the
code is not NONE (starting with the bad field's name for the input errors) and a plan exactly when
one was found; afterwards a good request must still be planned. The requests are cheap: each is
invalid somewhere or has a time budget of at most 50 ms (a zero budget, which selects the node's
default of 60 s, is never drawn), and the node's max_particles is 200. Deterministic: derandomized,
a fixed number of examples, no shrinking and no example database.
"""

from __future__ import annotations

import collections
import math
import re

from hypothesis import example, given, HealthCheck, Phase, settings, strategies as st
from rcerrt_msgs.msg import Belief, Configuration2D, GoalRegion, PlannerOptions
from rcerrt_msgs.srv import ComputePlan
from rcerrt_ros.testing.ros_harness import call_service, wait_for_service

Response = ComputePlan.Response
#: Random requests sent by the test, besides the two explicit examples (the README quotes the sum).
REQUESTS = 400
CODES = {getattr(Response, name): name for name in dir(Response) if name.isupper()
         and name != 'SLOT_TYPES'}
INPUT_ERRORS = (Response.INVALID_REQUEST, Response.INVALID_START, Response.INVALID_GOAL,
                Response.UNKNOWN_PLANNER,
                Response.UNKNOWN_SCENARIO)
FIELD_PREFIX = re.compile(r'(scenario|start|goal|options)(\.[a-z_]+|\[\d+\])*: \S')

special_floats = st.sampled_from([0.0, -0.0, 1e-300, -1e-9, 1.0, -1.0, 1e9, -1e9, math.nan,
                                  math.inf, -math.inf])
any_float = st.one_of(special_floats, st.floats(allow_nan=True, allow_infinity=True, width=64))
small_float = st.one_of(special_floats, st.floats(min_value=-3.0, max_value=3.0))
names = st.text(alphabet=st.characters(blacklist_characters='\x00', blacklist_categories=('Cs',)),
                max_size=12)


@st.composite
def configurations(draw, values=small_float) -> Configuration2D:
    return Configuration2D(x=draw(values), y=draw(values), theta=draw(values))


@st.composite
def beliefs(draw) -> Belief:
    kind = draw(st.sampled_from(['unset', 'gaussian', 'covariance', 'particles',
                                 'too many particles']))
    belief = Belief()
    if kind == 'unset':
        return belief
    if kind == 'too many particles':
        belief.particles = [Configuration2D(x=0.0, y=-0.55, theta=0.0)] * 201
        return belief
    if kind == 'particles':
        belief.particles = draw(st.lists(configurations(), min_size=1, max_size=4))
        return belief
    belief.mean = draw(st.one_of(st.just(Configuration2D(x=0.0, y=-0.55, theta=0.0)),
                                 configurations()))
    belief.particle_count = draw(st.one_of(st.integers(0, 250), st.integers(0, 2 ** 32 - 1)))
    if kind == 'gaussian':
        belief.std = draw(configurations(st.one_of(special_floats,
                                                   st.floats(min_value=-0.1, max_value=1.0))))
    else:
        belief.covariance = draw(st.lists(st.one_of(st.just(0.0), small_float), min_size=9,
                                          max_size=9))
    return belief


fractions = st.one_of(st.just(0.0), st.floats(min_value=0.0, max_value=1.0), small_float)


@st.composite
def goals(draw) -> GoalRegion:
    """Unset, two random corners, or a box in the world with a random (maybe empty) extent."""
    kind = draw(st.sampled_from(['unset', 'corners', 'box']))
    if kind == 'unset':
        return GoalRegion()
    if kind == 'corners':
        return GoalRegion(min=draw(configurations()), max=draw(configurations()),
                          fraction=draw(fractions))
    lower = [draw(st.floats(min_value=-1.6, max_value=1.6)),
             draw(st.floats(min_value=-2.7, max_value=0.5)),
             draw(st.floats(min_value=-0.5, max_value=0.5))]
    extent = [draw(st.one_of(st.just(0.0), st.floats(min_value=-0.1, max_value=0.6)))
              for _ in range(3)]
    upper = [low + size for low, size in zip(lower, extent)]
    return GoalRegion(min=Configuration2D(x=lower[0], y=lower[1], theta=lower[2]),
                      max=Configuration2D(x=upper[0], y=upper[1], theta=upper[2]),
                      fraction=draw(fractions))


cheap_time_budgets = st.one_of(st.floats(min_value=1e-6, max_value=0.05),
                               st.sampled_from([-1.0, -1e-9, 601.0, 1e300]),
                               st.just(math.nan), st.just(math.inf), st.floats(max_value=-1e-12))
START = Configuration2D(x=0.0, y=-0.55, theta=0.0)
#: A goal box around START: a belief at START is solved at once (a plan of one node).
AROUND_START = GoalRegion(min=Configuration2D(x=-0.1, y=-0.65, theta=-0.2),
                          max=Configuration2D(x=0.1, y=-0.45, theta=0.2), fraction=1.0)


def random_request(draw) -> ComputePlan.Request:
    """Every field drawn at random: mostly caught by the first checks."""
    request = ComputePlan.Request()
    request.scenario = draw(st.one_of(st.sampled_from(['', 'grasp', 'corner', 'slot', 'planner',
                                                       '../config/grasp',
                                                       '/etc/hostname']), names))
    request.start = draw(beliefs())
    request.goal = draw(goals())
    request.options = PlannerOptions(
        planner=draw(st.one_of(st.sampled_from(['', 'rcerrt', 'cerrt', 'rrt', 'RCERRT']), names)),
        time_budget=draw(cheap_time_budgets), seed=draw(st.integers(-2 ** 63, 2 ** 63 - 1)),
        gamma=draw(st.one_of(small_float, any_float)),
        particle_count=draw(st.one_of(st.just(0), st.integers(0, 2 ** 32 - 1))))
    request.execute = draw(st.booleans())
    return request


def _set(request: ComputePlan.Request, dotted: str, value) -> None:
    *path, name = dotted.split('.')
    target = request
    for part in path:
        target = getattr(target, part)
    setattr(target, name, value)


#: One field of a good request and what it may become: bad input one check at a time.
MUTATIONS = {
    'scenario': st.sampled_from(['corner', 'slot', 'grasp', 'nope']),
    'options.planner': st.sampled_from(['cerrt', 'rcerrt', 'rrt']),
    'options.time_budget': cheap_time_budgets,
    'options.seed': st.integers(-3, 2 ** 63 - 1),
    'options.gamma': st.one_of(st.floats(min_value=0.0, max_value=1.0), small_float),
    'options.particle_count': st.integers(0, 300),
    'start.mean': configurations(),
    'start.std': configurations(st.one_of(st.floats(min_value=-0.1, max_value=1.0),
                                          special_floats)),
    'start.particle_count': st.integers(0, 300),
    'start.covariance': st.one_of(st.just([1e-4, 0.0, 0.0, 0.0, 1e-4, 0.0, 0.0, 0.0, 0.01]),
                                  st.lists(small_float, min_size=9, max_size=9)),
    'start.particles': st.lists(st.one_of(st.just(START), configurations()), min_size=1,
                                max_size=4),
    'goal': st.one_of(st.just(AROUND_START), goals()),
    'goal.fraction': fractions,
    'execute': st.booleans(),
}


def mutated_request(draw) -> ComputePlan.Request:
    """Return a good request (low uncertainty, at most 50 ms) with one to three fields changed."""
    request = ComputePlan.Request()
    request.start = Belief(mean=START, std=Configuration2D(x=0.01, y=0.01, theta=0.01),
                           particle_count=20)
    request.options.time_budget = draw(st.floats(min_value=1e-6, max_value=0.05))
    for field in draw(st.lists(st.sampled_from(sorted(MUTATIONS)), min_size=1, max_size=3,
                               unique=True)):
        _set(request, field, draw(MUTATIONS[field]))
    return request


@st.composite
def requests(draw) -> ComputePlan.Request:
    return random_request(draw) if draw(st.integers(0, 3)) == 0 else mutated_request(draw)


def solved_at_once(execute: bool) -> ComputePlan.Request:
    """
    Return a request whose start lies in its goal.

    A plan at once (and EXECUTION_FAILED with ``execute``).
    """
    request = ComputePlan.Request(goal=AROUND_START, execute=execute)
    request.start = Belief(mean=START, std=Configuration2D(x=0.01, y=0.01, theta=0.01),
                           particle_count=20)
    request.options.time_budget = 0.05
    return request


def check_response(request: ComputePlan.Request, response: ComputePlan.Response) -> None:
    assert response.error_code in CODES, response.error_code
    code = CODES[response.error_code]
    assert response.error_code not in (Response.BUSY, Response.CANCELED), code
    if response.error_code == Response.NONE:
        assert response.error_msg == '' and response.plan.nodes and not request.execute
        return
    assert response.error_msg, code
    if response.error_code in INPUT_ERRORS:
        assert FIELD_PREFIX.match(response.error_msg), (code, response.error_msg)
        assert not response.plan.nodes
    if response.error_code == Response.EXECUTION_FAILED:
        assert request.execute and response.plan.nodes  # a plan, and no executor in this test


def test_random_requests_all_get_a_valid_answer_and_the_node_still_plans(start_node, ros_node,
                                                                         record_property):
    planner = start_node('planner',
                         ros_args=['-p', 'max_particles:=200', '-p', 'execute_timeout:=0.1'])
    client = ros_node.create_client(ComputePlan, '/rcerrt/make_plan')
    warm_up = ComputePlan.Request()
    warm_up.options.planner = 'warm-up'
    wait_for_service(ros_node, client, timeout=30.0, process=planner, warm_up=warm_up)
    seen: collections.Counter[str] = collections.Counter()

    @settings(max_examples=REQUESTS, derandomize=True, deadline=None, database=None,
              phases=[Phase.explicit, Phase.generate], suppress_health_check=list(HealthCheck))
    @given(request=requests())
    @example(request=solved_at_once(execute=False))
    @example(request=solved_at_once(execute=True))
    def answered(request: ComputePlan.Request) -> None:
        response = call_service(ros_node, client, request, timeout=30.0, process=planner)
        check_response(request, response)
        seen[CODES[response.error_code]] += 1

    answered()
    record_property('fuzz_responses_by_code', dict(seen))
    print(f'{sum(seen.values())} requests ({REQUESTS} random) answered: {dict(seen)}')
    assert sum(seen.values()) >= REQUESTS
    assert len(seen) >= 5, seen  # the requests reach several different checks
    good = ComputePlan.Request()
    good.start = Belief(mean=Configuration2D(x=0.0, y=-0.55, theta=0.0),
                        std=Configuration2D(x=0.01, y=0.01, theta=0.01), particle_count=20)
    good.options.time_budget = 30.0
    response = call_service(ros_node, client, good, timeout=60.0, process=planner)
    assert response.error_code == Response.NONE, response.error_msg
    assert planner.is_running()
