"""
End to end over DDS: the three executables, ComputePlan, then ExecutePlan on the simulated gripper.

Sim time: gripper_sim publishes /clock and the executor runs on it, in lockstep, so the execution
does not depend on how fast this machine steps the physics. The simulator runs at real time while
the planner works (so that it leaves the planner the CPU), and as fast as the machine allows
during the execution.
"""

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rcerrt_msgs.msg import Belief, Configuration2D
from rcerrt_msgs.srv import ComputePlan
from rcerrt_ros.commander import TaskResult
from rcerrt_ros.nodes.conversions import planar_yaw
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path
from rcerrt_ros.testing import ros_harness

GOAL = load_scenario(resolve_scenario_path('grasp')).goal
PLAN_ITERATIONS = 2500  # the delta 0.7 test's planning budget (see the test)
PLANNING_REAL_TIME_FACTOR = 1.0
EXECUTION_REAL_TIME_FACTOR = 6.0  # more than 2 cores keep up with: lockstep sets the pace


def start_system(start_node, trial_seed: int, start_pose: list[float] | None = None,
                 planner_seed: int = 1,
                 physics: str = 'realistic'):
    # Lockstep: the executor's reaction times in simulated time do not depend on the machine's
    # load.
    sim_args = ['-p', f'seed:={trial_seed}', '-p', 'publish_clock:=true', '-p',
                f'real_time_factor:={PLANNING_REAL_TIME_FACTOR}',
                '-p', 'lockstep:=true', '-p', f'physics:={physics}']
    if start_pose is not None:
        sim_args += ['-p', 'start_pose:=[' + ','.join(str(v) for v in start_pose) + ']']
    processes = [start_node('gripper_sim', ros_args=sim_args),
                 # The executor's wall-clock stale-sensor check is tested elsewhere; on a loaded CI
                 # machine the simulator may stall for a moment, which must not fail this test.
                 start_node('executor',
                            ros_args=['-p', 'use_sim_time:=true', '-p',
                                      'wall_sensor_timeout:=15.0']),
                 start_node('planner', ros_args=['-p', f'seed:={planner_seed}'])]
    return processes


def plan_and_execute(commander, processes, request: ComputePlan.Request, timeout: float = 400.0,
                     replan: bool = False):
    """
    Plan with the planner's ComputePlan action and execute the plan.

    Both through the commander.
    """
    def all_running() -> None:
        for process in processes:
            process.check_running()

    commander.check = all_running
    commander.wait_until_ready(60.0)
    planning = commander.compute_plan(start=request.start, options=request.options)
    assert commander.wait_for_task(planning,
                                   request.options.time_budget + 60.0) is TaskResult.SUCCEEDED, \
        planning.result.error_msg
    response = planning.result
    assert response.error_code == ComputePlan.Response.NONE, response.error_msg
    commander.set_real_time_factor(EXECUTION_REAL_TIME_FACTOR)
    execution = commander.execute_plan(response.plan, replan_on_unexpected=replan)
    assert execution.accepted
    commander.wait_for_task(execution, timeout)
    result = execution.result
    assert result is not None, f'no execution result (status {execution.status})'
    pose = ros_harness.wait_for_message(commander, PoseStamped, '/gripper/ground_truth',
                                        timeout=10.0, process=processes[0])
    # The simulator's angle is continuous (it may have turned by a full turn): wrap it.
    final = np.array([pose.pose.position.x, pose.pose.position.y,
                      planar_yaw(pose.pose.orientation)])
    return response, result, final


def test_low_uncertainty_plan_executes(start_node, commander):
    processes = start_system(start_node, trial_seed=0, start_pose=[0.004, -0.553, 0.008])
    request = ComputePlan.Request()
    request.start = Belief(mean=Configuration2D(x=0.0, y=-0.55, theta=0.0),
                           std=Configuration2D(x=0.01, y=0.01, theta=0.01), particle_count=20)
    request.options.time_budget = 30.0
    response, result, final = plan_and_execute(commander, processes, request)
    assert result.success, result.error_msg
    assert GOAL.contains(final[None])[0], final


@pytest.mark.slow
def test_branching_plan_at_delta_07_picks_a_branch_from_a_sensed_event(start_node, commander):
    # The scenario's default belief (delta 0.7) on the default physics (realistic: friction 0.3,
    # sensor noise). Planner seed 0 within 2500 iterations, the demo's plan: the budget is counted
    # in iterations, so that the plan is the same however loaded the machine is (33 nodes,
    # predicted 0.955; in-process it succeeded in 19 of 20 true starts,
    # benchmarks/results/README.md); the simulator's first draw with seed 3.
    processes = start_system(start_node, trial_seed=3, planner_seed=0)
    request = ComputePlan.Request()
    request.options.max_iterations = PLAN_ITERATIONS
    # the wall-clock limit only guards against a hang: a slow CI must not time out
    request.options.time_budget = 600.0
    # As in the demo, with replanning: over DDS the executor stops a little later than the model
    # predicts (event timing), and a pad can brush the world where the plan expects no contact.
    # That is what replanning is for; the plan's own branch choices are checked below all the
    # same.
    response, result, final = plan_and_execute(commander, processes, request, replan=True)
    assert any(node.is_branch_point for node in response.plan.nodes)
    assert any('fingertip' in text for text in result.branches_taken), list(result.branches_taken)
    assert result.success, result.error_msg
    # The plan reaches the goal 2 cm inside its bounds (the scenario's goal_margin), room for the
    # end pose's variation over DDS (event timing): the true pose is in the goal itself.
    assert GOAL.contains(final[None])[0], final
