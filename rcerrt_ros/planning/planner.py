"""
CERRT and Reactive CERRT over particle beliefs.

Both planners grow an RRT whose nodes are beliefs: a particle set in one consistent contact state.
An extension simulates one action (connect, guarded or slide) for every particle.

* :class:`CerrtPlanner` rejects an extension whose particles end in different contact states.
* :class:`ReactiveCerrtPlanner` splits such an outcome into *sibling states*, one per observable
  signature (the sensing sides in contact), provided each sibling is consistent in its full contact
  state; siblings the sensors cannot tell apart are rejected. The siblings are then merged back,
  either into one of them (the primary) with one guarded, slide or connect action per secondary, or
  all into a new state with one common action. Only the merged primary enters the tree, with the
  siblings and their merge actions recorded; the extracted plan has a branch per sibling, keyed by
  its signature.

Usage, as in OMPL::

    problem = Problem(load_scenario('config/grasp.yaml'), seed=3)
    planner = ReactiveCerrtPlanner(problem)
    status = planner.solve(Termination(time_budget=60.0))
    if status:
        plan = planner.plan()
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
import functools
import logging
import time

import numpy as np
from rcerrt_ros.exceptions import ProblemError, RcerrtError
from rcerrt_ros.planning.belief import (belief_covariance, belief_mean, ParticleStatistics,
                                        sample_gaussian,
                                        sample_start_particles)
from rcerrt_ros.planning.forward_model import (Action, ActionType, ForwardSimulator, MotionNoise,
                                               Outcome, SimulationInterrupted, StopReason)
from rcerrt_ros.planning.geometry import rotate_vectors, wrap_angle
from rcerrt_ros.planning.observation import ObservationModel
from rcerrt_ros.planning.problem import (PlannerStatistics, PlannerStatus, Problem, Progress,
                                         Termination, TerminationClock)
from rcerrt_ros.planning.scenario import PlannerSettings
from rcerrt_ros.planning.simplify import PlanLength, shorten_free_chains
from rcerrt_ros.planning.validation import PlanValidation, possible_sides, validate_plan

LOGGER = logging.getLogger(__name__)

#: Penetration [m] beyond which a simulated outcome is treated as a failed simulation.
MAX_PENETRATION = 0.003
#: Failing start particles one repair adds to the planner's start belief.
_REPAIR_BATCH = 10
#: Mixed into the seed of the validation particles, so that they differ from the planner's.
_VALIDATION_SALT = 0x7A11
#: Mixed into the seed of the shortcut simulations' motion noise.
_SIMPLIFY_SALT = 0x5C07
#: Mixed into the seed of the motion noise of the goal connect tried from the root.
_ROOT_GOAL_SALT = 0x6EA1
#: Candidate start configurations drawn per particle a thin sibling lacks.
_REFILL_CANDIDATES = 4


@dataclass
class BeliefState(ParticleStatistics):
    """
    A particle set in one contact state.

    Attributes:
        particles: ``(N, 3)`` configurations.
        bits: ``(NR, NW)`` contact state shared by every particle.
        sensed: ``(NR,)`` sensing sides in contact (the observable signature).
        normals: ``(NR, 2)`` mean unit contact normal per robot surface, gripper frame (0 if none).
        travel: Mean distance moved by the action that produced this state [m].
        travel_bin: Bin of the travelled distance when the signature uses proprioception, else -1.
        forces: ``(S, 2)`` mean quasi-static force on each sensor pad on arrival, gripper frame
            [N].
    """

    particles: np.ndarray
    bits: np.ndarray
    sensed: np.ndarray
    normals: np.ndarray
    travel: float = 0.0
    travel_bin: int = -1
    forces: np.ndarray | None = None

    @property
    def in_contact(self) -> bool:
        """Whether any part of the gripper touches the world."""
        return bool(self.bits.any())

    @functools.cached_property
    def mean(self) -> np.ndarray:
        """Mean configuration (computed once: a state's particles never change)."""
        return belief_mean(self.particles)

    @functools.cached_property
    def covariance(self) -> np.ndarray:
        """Return the 3x3 covariance, computed once."""
        return belief_covariance(self.particles)


@dataclass
class SiblingBranch:
    """
    One sibling state of a split and how it rejoins the primary.

    Attributes:
        state: The sibling right after the splitting action.
        merge_action: The action that merges it (None for the primary of an into-existing merge).
        merged: The sibling's particles after the merge action (None when ``merge_action`` is
            None).
        reaches_goal: True for a contingent branch that reaches the goal instead of merging.
    """

    state: BeliefState
    merge_action: Action | None = None
    merged: BeliefState | None = None
    reaches_goal: bool = False


@dataclass
class TreeNode:
    """
    A node of the search tree.

    Attributes:
        id: Index in the tree.
        parent: Parent id, -1 for the root.
        action: Action from the parent (None for the root).
        state: The belief (for a merged node: the union of all merged siblings).
        siblings: Sibling branches when the action split the belief (primary first).
        strategy: ``existing`` or ``new`` for a merged node, empty otherwise.
        failures: Failed extensions from this node.
        is_goal: Whether the belief satisfies the goal.
    """

    id: int  # noqa: A003  (the tree node's id, as in the plan it becomes)
    parent: int
    action: Action | None
    state: BeliefState
    siblings: list[SiblingBranch] = field(default_factory=list)
    strategy: str = ''
    failures: int = 0
    is_goal: bool = False


class CerrtPlanner:
    """
    Contact-Exploiting RRT (the non-reactive baseline).

    Args:
        problem: Scenario, start belief and goal.
        settings: Planner settings; the scenario's defaults when None.
        seed: Random seed; ``settings.seed`` when None.
    """

    name = 'cerrt'
    reactive = False

    def __init__(self, problem: Problem, settings: PlannerSettings | None = None,
                 seed: int | None = None) -> None:
        self.problem = problem
        self.settings = settings if settings is not None else problem.scenario.planner
        self.seed = self.settings.seed if seed is None else seed
        self.rng = np.random.default_rng(self.seed)
        self.model = problem.model
        self.simulator = self._simulator(self.settings.model_friction,
                                         self.settings.friction_spread)
        #: The model found plans are judged in: the planning model but for its friction.
        self.validation_simulator = self.simulator
        if self.settings.validation_friction > 0.0:
            self.validation_simulator = self._simulator(self.settings.validation_friction,
                                                        self.settings.validation_friction_spread)
        self.metric = np.array([1.0, 1.0, self.settings.rotation_radius])
        # The model-error margin widens the true motion noise of actions from contact (root sum of
        # squares per axis).
        self.motion_noise = MotionNoise.of(problem.scenario.motion_noise,
                                           self.settings.model_error)
        self.nodes: list[TreeNode] = []
        self.statistics = PlannerStatistics()
        self.solution: int | None = None
        self.error: ProblemError | None = None
        #: The found plan's run in the model from fresh start particles (None before one is found).
        self.validation: PlanValidation | None = None
        #: The predicted success of every plan validated by the last solve, in order (repairs after
        #: the first).
        self.validation_rounds: list[float] = []
        self._shortened = None
        self._early_stop_reason = ''

    # ------------------------------------------------------------------ public API
    def solve(self, termination: Termination, progress: Progress | None = None) -> PlannerStatus:
        """
        Grow the tree until the goal is reached or ``termination`` says stop.

        ``progress``, when given, is called every 10 iterations with (iterations, tree nodes,
        elapsed seconds).

        Then validate the plan found, repair it while the termination allows
        (:meth:`_validate_and_repair`) and shorten it. The validation and shortening of the last
        plan run even where the budget is spent (about a second for 200 particles).

        Returns:
            ``EXACT_SOLUTION``, ``TIMEOUT``, ``CANCELED``, ``INVALID_START`` or ``INVALID_GOAL``
            (the reason is kept in :attr:`error`).
        """
        clock = termination.start()
        self.statistics = PlannerStatistics()
        self.validation = None
        self.validation_rounds = []
        self._shortened = None
        try:
            self.problem.check()
            root_state = self._start_state()
        except ProblemError as error:
            self.error = error
            return (PlannerStatus.INVALID_GOAL if error.code == 'INVALID_GOAL'
                    else PlannerStatus.INVALID_START)
        status = self._grow(clock, root_state, progress)
        if status:
            self.statistics.first_solution_time = clock.elapsed
            self.statistics.first_solution_iterations = self.statistics.iterations
        if status and self.settings.validation_particles > 0:
            self._validate_and_repair(clock, progress)
        if status:
            self._simplify()
        self.statistics.tree_nodes = len(self.nodes)
        self.statistics.planning_time = clock.elapsed
        if self.solution is not None:
            self.statistics.branch_points = sum(1 for n in self.solution_path() if n.siblings)
        return status

    def _grow(self, clock: TerminationClock, root_state: BeliefState,
              progress: Progress | None = None) -> PlannerStatus:
        """Grow a tree from ``root_state`` until the goal is reached or ``clock`` stops it."""
        self.nodes = [TreeNode(0, -1, None, root_state, is_goal=self._in_goal(root_state))]
        self.solution = 0 if self.nodes[0].is_goal else None
        if self.solution is None and self.problem.goal.contains(root_state.mean[None, :])[0]:
            self.solution = self._connect_root_to_goal()
        status = PlannerStatus.EXACT_SOLUTION
        # One iteration can simulate dozens of actions (merging), one action hundreds of sub-steps:
        # a cancel also stops the iteration at the simulator's next sub-step. Nodes enter the tree
        # only after their simulations, so the tree stays as before the unfinished step.
        self.simulator.interrupt = clock.termination.cancel
        try:
            while self.solution is None:
                stop = clock.reached(self.statistics.iterations)
                if stop is not None:
                    status = stop
                    break
                self.statistics.iterations += 1
                self._iterate()
                if progress is not None and self.statistics.iterations % 10 == 0:
                    progress(self.statistics.iterations, len(self.nodes), clock.elapsed)
        except SimulationInterrupted:
            status = PlannerStatus.CANCELED
        finally:
            self.simulator.interrupt = None
        return status

    def _connect_root_to_goal(self) -> int | None:
        """
        Try the goal connect from a root whose mean lies in the goal region.

        Such a belief (a replan's, after a contact at the end of a plan) misses the goal only by
        its margin or its spread, so one connect to the goal's centre may reach it, where the
        search would first grow wherever its samples lead. A root outside the region is left to
        the search (from above the object a straight connect would skip every contact the plan
        can use to localise). The attempt is kept only when it reaches the goal, and its motion
        noise comes from a generator of its own, so that a failed attempt leaves the search as it
        is without it.

        Returns:
            The goal node's id, or None.
        """
        root = self.nodes[0]
        action = self._connect_action(root.state, self.problem.goal.center, limit=False)
        search_rng = self.rng
        self.rng = np.random.default_rng([self.seed, _ROOT_GOAL_SALT, self.statistics.repairs])
        try:
            reached = self._extend(root, action)
        finally:
            self.rng = search_rng
        if reached is not None and reached.is_goal:
            return reached.id
        del self.nodes[1:]
        return None

    def _simulator(self, friction: float, friction_spread: float) -> ForwardSimulator:
        """Return the planner's forward model with this friction and its spread."""
        return ForwardSimulator(self.model, self.settings.rotation_radius,
                                damping=self.problem.scenario.gripper.damping,
                                speed=self.settings.execution_speed,
                                force_threshold=self.settings.contact_force_threshold,
                                observation=ObservationModel.from_settings(self.settings),
                                friction=friction, friction_spread=friction_spread)

    def _validate_and_repair(self, clock: TerminationClock,
                             progress: Progress | None = None) -> None:
        """
        Predict the found plan's success from fresh start particles, and repair it below the mark.

        Below ``min_success``, plan again with the failing particles added to the start belief
        while the budget lasts (at most ``max_repairs`` times), and keep the plan predicted best.
        A repair plans anew from a larger belief, so it takes about as long as the first solve:
        one starts only while the budget leaves as many iterations, and as many seconds of its
        clock, as the first solve took (this is called as that solve ends). A repair started
        with less room would almost never end before the budget, which the caller would only
        have waited for.

        Each round is judged on particles drawn afresh, so that the particles a repair adds do not
        flatter its own figure. A given (not sampled) start belief is validated on its own
        particles and not repaired.
        """
        first_cost = clock.budget_elapsed
        rng = np.random.default_rng([self.seed, _VALIDATION_SALT])
        sampled = self.problem.start_is_sampled
        best = self._validated(rng, sampled)
        self.statistics.first_predicted_success = best[0].predicted_success
        kept = 0
        while best[0].predicted_success < self.settings.min_success and sampled:
            if (clock.reached(self.statistics.iterations) is not None
                    or self.statistics.repairs >= self.settings.max_repairs):
                break
            if not clock.leaves_room(self.statistics.iterations,
                                     self.statistics.first_solution_iterations, first_cost):
                LOGGER.info('no repair: the budget leaves less than the first solve took '
                            '(%d iterations, %.1f s)', self.statistics.first_solution_iterations,
                            first_cost)
                break
            failing = best[0].failing_particles
            added = failing[rng.choice(len(failing), min(len(failing), _REPAIR_BATCH),
                                       replace=False)]
            self.problem = self.problem.with_start(np.concatenate([best[2].start, added]))
            self.statistics.repairs += 1
            try:
                status = self._grow(clock, self._start_state(), progress)
            except (ProblemError, SimulationInterrupted):
                break
            if not status:
                break
            candidate = self._validated(rng, sampled)
            if candidate[0].predicted_success > best[0].predicted_success:
                best, kept = candidate, self.statistics.repairs
        validation, (self.nodes, self.solution), self.problem = best
        self.statistics.kept_round = kept
        self.validation = validation
        self.statistics.predicted_success = validation.predicted_success

    def _validated(self, rng: np.random.Generator, sampled: bool
                   ) -> tuple[PlanValidation, tuple[list['TreeNode'], int | None], Problem]:
        """
        Return the validation of the current solution, with what restores it.

        It runs on fresh particles of the scenario's start belief when the start was ``sampled``
        from it, else on the start particles.
        """
        started = time.perf_counter()
        if sampled:
            particles = sample_start_particles(self.model, self.problem.scenario.start, rng,
                                               self.settings.validation_particles)
        else:
            particles = self.problem.start
        validation = validate_plan(self.plan(), self.model, self.validation_simulator,
                                   self.problem.goal, particles, rng, self.motion_noise)
        self.statistics.validation_time += time.perf_counter() - started
        self.validation_rounds.append(validation.predicted_success)
        LOGGER.info('plan of %d tree nodes: %s', len(self.nodes), validation.describe())
        return validation, (self.nodes, self.solution), self.problem

    def solution_path(self) -> list[TreeNode]:
        """
        Tree nodes from the root to the goal node.

        Raises:
            RcerrtError: when there is no solution.
        """
        if self.solution is None:
            raise RcerrtError('no solution: solve() did not reach the goal')
        path = []
        index = self.solution
        while index >= 0:
            path.append(self.nodes[index])
            index = self.nodes[index].parent
        return path[::-1]

    def plan(self):
        """
        Return the solution as a :class:`~rcerrt_ros.planning.plan.Plan`.

        It is shortened where ``simplify`` found shortcuts, and holds the statistics of the last
        solve. A validated plan's nodes carry the validation's pressed lengths
        (:attr:`~rcerrt_ros.planning.plan.PlanNode.pressed_travel`).
        """
        from rcerrt_ros.planning.plan import Plan
        if self._shortened is not None:
            plan = replace(self._shortened, statistics=self.statistics.to_dict())
        else:
            plan = Plan.from_planner(self)
        if self.validation is not None:
            plan = plan.with_pressed_travel(self.validation.pressed_travel)
        return plan

    def planner_data(self) -> dict:
        """
        Return the whole search tree of the last solve (JSON-friendly), as OMPL's planner data.

        See :func:`~rcerrt_ros.planning.plan.planner_data` (its schema) and
        :func:`~rcerrt_ros.planning.plan.planner_data_graphml`.
        """
        from rcerrt_ros.planning.plan import planner_data
        return planner_data(self)

    def _simplify(self) -> None:
        """
        Shorten the found plan's free-space chains.

        Keep the result when it is shorter and, where the plan was validated, predicted to succeed
        as often on the same particles.
        """
        plan = self.plan()
        before = PlanLength.of(plan, self.settings.rotation_radius)
        self.statistics.plan_actions_before = self.statistics.plan_actions = before.actions
        self.statistics.path_length_before = self.statistics.path_length = before.path_length
        if not self.settings.simplify:
            return
        rng = np.random.default_rng([self.seed, _SIMPLIFY_SALT])
        shortened, shortcuts = shorten_free_chains(plan, self.simulator, self.motion_noise, rng)
        if not shortcuts:
            return
        if self.validation is not None:
            validation = validate_plan(shortened, self.model, self.validation_simulator,
                                       self.problem.goal, self.validation.particles, rng,
                                       self.motion_noise)
            if validation.predicted_success < self.validation.predicted_success:
                LOGGER.info('shortened plan dropped: %s', validation.describe())
                return
            self.validation = validation
            self.statistics.predicted_success = validation.predicted_success
        after = PlanLength.of(shortened, self.settings.rotation_radius)
        self._shortened = shortened
        self.statistics.shortcuts = shortcuts
        self.statistics.plan_actions, self.statistics.path_length = (after.actions,
                                                                     after.path_length)

    # ------------------------------------------------------------------ one iteration
    def _iterate(self) -> None:
        target = self._sample()
        node = self._select(target)
        action = self._choose_action(node.state, target)
        new = self._extend(node, action)
        if new is None:
            node.failures += 1
            return
        if new.is_goal:
            self.solution = new.id
            return
        goal_action = self._connect_action(new.state, self.problem.goal.center, limit=False)
        reached = self._extend(new, goal_action)
        if reached is not None and reached.is_goal:
            self.solution = reached.id

    def _sample(self) -> np.ndarray:
        goal = self.problem.goal
        if self.rng.random() < self.settings.goal_bias:
            return self.rng.uniform(goal.lower, goal.upper)
        world = self.problem.scenario.world
        low = np.array([world.bounds_min[0], world.bounds_min[1], -np.pi])
        high = np.array([world.bounds_max[0], world.bounds_max[1], np.pi])
        return self.rng.uniform(low, high)

    def _distance(self, means: np.ndarray, target: np.ndarray) -> np.ndarray:
        delta = means - target
        delta[:, 2] = wrap_angle(delta[:, 2])
        return np.linalg.norm(delta * self.metric, axis=1)

    def _select(self, target: np.ndarray) -> TreeNode:
        """Among the nearest non-exhausted nodes, the one minimising the gamma-weighted cost."""
        candidates = [n for n in self.nodes if n.failures < self.settings.max_failures]
        if not candidates:
            for node in self.nodes:
                node.failures = 0
            candidates = self.nodes
        means = np.array([n.state.mean for n in candidates])
        distance = self._distance(means, target)
        nearest = np.argsort(distance, kind='stable')[:self.settings.nearest]
        uncertainty = np.array([np.sqrt(np.trace(candidates[i].state.covariance
                                                 * np.outer(self.metric, self.metric)))
                                for i in nearest])
        gamma = self.settings.gamma
        cost = (gamma * uncertainty / max(float(uncertainty.max()), 1e-9)
                + (1.0 - gamma) * distance[nearest] / max(float(distance[nearest].max()), 1e-9))
        return candidates[int(nearest[int(np.argmin(cost))])]

    # ------------------------------------------------------------------ actions
    def _direction(self, state: BeliefState, target: np.ndarray) -> tuple[np.ndarray, float]:
        delta = target - state.mean
        delta[2] = float(wrap_angle(delta[2]))
        length = float(np.linalg.norm(delta * self.metric))
        return delta, length

    def _connect_action(self, state: BeliefState, target: np.ndarray,
                        limit: bool = True) -> Action:
        delta, length = self._direction(state, target)
        if limit and length > self.settings.connect_length:
            delta = delta * (self.settings.connect_length / length)
        return Action(ActionType.CONNECT, delta)

    def _guarded_action(self, state: BeliefState, target: np.ndarray) -> Action:
        delta, length = self._direction(state, target)
        return Action(ActionType.GUARDED,
                      self._cap_rotation(delta / max(length, 1e-9) * self.settings.guarded_length))

    def _slide_action(self, state: BeliefState, target: np.ndarray, press: float) -> Action:
        """Move towards the target while pressing into the current contacts."""
        delta, length = self._direction(state, target)
        direction = delta / max(length, 1e-9)
        normal = self._world_normal(state)
        direction = direction + np.array([-normal[0], -normal[1], 0.0]) * press
        norm = float(np.linalg.norm(direction * self.metric))
        return Action(ActionType.SLIDE,
                      self._cap_rotation(direction / max(norm, 1e-9) * self.settings.slide_length))

    def _cap_rotation(self, motion: np.ndarray) -> np.ndarray:
        """Limit the commanded rotation of a guarded or slide motion to ``max_action_rotation``."""
        cap = self.settings.max_action_rotation
        if abs(motion[2]) > cap:
            motion = motion.copy()
            motion[2] = np.sign(motion[2]) * cap
        return motion

    def _world_normal(self, state: BeliefState) -> np.ndarray:
        """Mean contact normal of a state in the world frame (zero in free space)."""
        present = np.any(state.bits, axis=1)
        if not np.any(present):
            return np.zeros(2)
        normal = rotate_vectors(state.mean[2], state.normals[present].sum(axis=0))
        norm = float(np.linalg.norm(normal))
        return normal / norm if norm > 1e-9 else np.zeros(2)

    def _choose_action(self, state: BeliefState, target: np.ndarray) -> Action:
        """Slide (in contact) or guarded (in free space) with probability gamma, else connect."""
        if self.rng.random() < self.settings.gamma:
            if state.in_contact:
                return self._slide_action(state, target, press=float(self.rng.uniform(0.2, 1.5)))
            return self._guarded_action(state, target)
        return self._connect_action(state, target)

    # ------------------------------------------------------------------ extension
    def _simulate(self, particles: np.ndarray, action: Action,
                  start_sensed: np.ndarray | None = None,
                  split: bool = False, target_bits: np.ndarray | None = None) -> Outcome:
        """
        Forward-simulate ``action``, stopping as soon as the outcome is certain to be rejected.

        That is when a finished particle ends where the extension cannot take it, and with
        ``reject_silent_touches`` when a particle touches the world on the way with a surface
        that senses nothing: the executor would push on a contact it cannot sense, so the plan
        does not rely on the model's account of it, even where the touch ends before the motion.

        Args:
            particles: ``(P, 3)`` start configurations.
            action: The action to simulate.
            start_sensed: ``(P, NR)`` or ``(NR,)`` sides sensed at the start, or None (see
                :meth:`ForwardSimulator.simulate`).
            split: True when particles may end in several states told apart by their signature
                (an R-CERRT extension); False when every particle must end in one state with one
                signature (a CERRT extension, a merge).
            target_bits: The contact state every particle must end in (a merge into a sibling).
        """
        noise = self.motion_noise.draw(self.rng, particles.shape,
                                       start_sensed is not None and bool(np.any(start_sensed)))
        self._early_stop_reason = ''

        def stop_early(bits: np.ndarray, sensed: np.ndarray, travel: np.ndarray) -> bool:
            keys = self._keys(sensed, travel)
            states = bits.reshape(len(bits), -1)
            if split:
                state_of: dict[bytes, bytes] = {}
                conflict = any(state_of.setdefault(key.tobytes(), state.tobytes())
                               != state.tobytes()
                               for key, state in zip(keys, np.packbits(states, axis=1)))
            else:
                conflict = bool(np.any(keys != keys[0]) or np.any(states != states[0]))
            if conflict:
                self._early_stop_reason = 'inconsistent'
                return True
            if not np.all(self._acceptable_states(bits)) or (
                    target_bits is not None and np.any(bits != target_bits)):
                self._early_stop_reason = 'unacceptable'
                return True
            return False

        probe = self._probe(particles)
        if probe is None:
            return self._run(particles, action, noise, start_sensed, stop_early)
        # The particles at the ends of the belief decide most rejections: simulate them first
        # (each particle's outcome does not depend on the others simulated with it).
        rest = np.setdiff1d(np.arange(len(particles)), probe)

        def subset(index: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
            sensed = (start_sensed if start_sensed is None or np.ndim(start_sensed) == 1
                      else start_sensed[index])
            return (None if noise is None else noise[index]), sensed

        probe_noise, probe_sensed = subset(probe)
        first = self._run(particles[probe], action, probe_noise, probe_sensed, stop_early)
        if first.stopped().any() or not self._valid_outcome(first, action, probe_sensed):
            self._early_stop_reason = self._early_stop_reason or 'invalid'
            return Outcome.combine([(probe, first),
                                    (rest, Outcome.not_simulated(particles[rest], first))])

        def stop_with_probe(bits: np.ndarray, sensed: np.ndarray, travel: np.ndarray) -> bool:
            return stop_early(np.concatenate([first.bits, bits]),
                              np.concatenate([first.sensed, sensed]),
                              np.concatenate([first.travel, travel]))

        second = self._run(particles[rest], action, *subset(rest), stop_with_probe)
        return Outcome.combine([(probe, first), (rest, second)])

    def _run(self, particles: np.ndarray, action: Action, noise: np.ndarray | None,
             start_sensed: np.ndarray | None,
             stop_early: Callable[[np.ndarray, np.ndarray, np.ndarray], bool]) -> Outcome:
        """
        Run one :meth:`ForwardSimulator.simulate` of :meth:`_simulate`.

        It stops at a silent touch with ``reject_silent_touches`` (which then sets the early
        stop reason).
        """
        outcome = self.simulator.simulate(
            particles, action, noise, start_sensed, stop_early,
            self.settings.reject_silent_touches and not self.settings.allow_silent_contacts)
        if np.any(outcome.reason == StopReason.SILENT_CONTACT):
            self._early_stop_reason = 'unacceptable'
        return outcome

    def _probe(self, particles: np.ndarray) -> np.ndarray | None:
        """
        Return the indices of the particles simulated first.

        The extremes in orientation and the one nearest the mean (None for small beliefs, simulated
        in one go).
        """
        if len(particles) < 8:
            return None
        mean = belief_mean(particles)
        theta = wrap_angle(particles[:, 2] - mean[2])
        nearest = int(np.argmin(self._distance(particles, mean)))
        return np.unique([int(np.argmin(theta)), int(np.argmax(theta)), nearest])

    def _valid_outcome(self, outcome: Outcome, action: Action,
                       start_sensed: np.ndarray | None = None) -> bool:
        """
        Tell whether the outcome of ``action`` from ``start_sensed`` is valid.

        It is with no failed simulation, no pad force so close to the detector threshold that the
        executor may or may not report it, no sensed side that a located contact off by the
        margin, or a force turned by it, would read as another side, no connect that contacts
        turned off its line by more than ``max_connect_deflection``, and no pad handing its load
        over (:meth:`_hands_over`).
        """
        if (action.type == ActionType.CONNECT
                and np.any(outcome.deflection > self.settings.max_connect_deflection)):
            self.statistics.rejected_deflected_connect += 1
            return False
        if self._hands_over(outcome, action, start_sensed):
            self.statistics.rejected_handover += 1
            return False
        return bool(np.all(outcome.penetration <= MAX_PENETRATION)
                    and not np.any(outcome.reason == StopReason.STEP_LIMIT)
                    and not np.any(outcome.ambiguous(self.settings.contact_force_threshold,
                                                     self.settings.force_margin))
                    and self._clear_of_unsensed_contacts(outcome))

    def _hands_over(self, outcome: Outcome, action: Action,
                    start_sensed: np.ndarray | None) -> bool:
        """
        Whether a pad sensed throughout a contact change ends below ``handover_margin``.

        Guarded and slide moves only: where the sensed set changes (a contact arrives or leaves)
        while a pad stays sensed, that pad must keep a force of at least ``handover_margin``
        times the threshold. The new contact takes the load from it, and the executor, which
        stops a little after the model, may find it unloaded.
        """
        margin = self.settings.handover_margin
        if margin <= 1.0 or action.type == ActionType.CONNECT or start_sensed is None:
            return False
        start = np.broadcast_to(start_sensed, outcome.sensed.shape)
        changed = np.any(outcome.sensed != start, axis=1)
        if not changed.any():
            return False
        weak = (np.linalg.norm(outcome.forces, axis=2)
                < self.settings.contact_force_threshold * margin)
        for pad, ids in enumerate(self.model.sensor_surface_ids):
            kept = start[:, ids].any(axis=1) & outcome.sensed[:, ids].any(axis=1)
            if np.any(changed & kept & weak[:, pad]):
                return True
        return False

    def _clear_of_unsensed_contacts(self, outcome: Outcome) -> bool:
        """Whether every pad that senses nothing keeps ``clearance_margin`` from the world."""
        margin = self.settings.clearance_margin
        if margin <= 0.0:
            return True
        pads = [outcome.sensed[:, ids].any(axis=1) for ids in self.model.sensor_surface_ids]
        if all(pad.all() for pad in pads):
            return True
        gaps = self.model.separation(
            outcome.configs)[:, len(self.problem.scenario.gripper.parts):, :].min(axis=2)
        close = np.stack([~pad for pad in pads], axis=1) & (gaps < margin)
        if close.any():
            self.statistics.rejected_close_pad += 1
            return False
        return True

    def _confusable(self, outcome: Outcome, groups: list[np.ndarray], keys: np.ndarray) -> bool:
        """
        Whether a reading of one group's particle may be read as another group's signature.

        The reading is taken within the observation margins (``keys``: one row per particle, as
        :meth:`_signature_keys`).
        """
        sensed_columns = outcome.sensed.shape[1]
        for members in groups:
            possible = possible_sides(self.model, self.simulator.observation, outcome, members)
            own = keys[members[0]]
            for other in groups:
                key = keys[other[0]]
                if other is members or np.any(key[sensed_columns:] != own[sensed_columns:]):
                    continue
                target = key[:sensed_columns].astype(bool)
                same_pads = all(outcome.sensed[members][:, ids].any(axis=1).all()
                                == target[ids].any()
                                for ids in self.model.sensor_surface_ids)
                if same_pads and np.any(np.all(possible[:, target], axis=1)):
                    return True
        return False

    def _state(self, outcome: Outcome, members: np.ndarray, travel_bin: int = -1) -> BeliefState:
        normals = outcome.normals[members].sum(axis=0)
        norms = np.linalg.norm(normals, axis=1, keepdims=True)
        normals = np.where(norms > 1e-9, normals / np.maximum(norms, 1e-9), 0.0)
        return BeliefState(outcome.configs[members].copy(), outcome.bits[members[0]].copy(),
                           outcome.sensed[members[0]].copy(), normals,
                           float(outcome.travel[members].mean()),
                           travel_bin, outcome.forces[members].mean(axis=0))

    def _start_state(self) -> BeliefState:
        particles = self.problem.start
        summary = self.model.summarize(particles)
        keys = summary.bits.reshape(len(particles), -1)
        if np.any(keys != keys[0]):
            raise ProblemError('start', 'start particles are in different contact states',
                               'INVALID_START')
        forces = np.zeros((len(particles), len(self.model.sensor_surface_ids), 2))
        torques = np.zeros(forces.shape[:2])
        # A start in contact (e.g. a replanning belief) senses the sides it touches, as the
        # executor believes the root's signature: guarded and slide moves from it end on a change
        # of that contact, as from any other node in contact. A free start senses nothing.
        sensed = self.model.sensed_sides(summary.bits, summary.normals)
        outcome = Outcome(particles.copy(), summary.bits, summary.normals, sensed,
                          np.zeros(len(particles)), np.zeros(len(particles), dtype=int),
                          summary.penetration, forces, torques, np.zeros(len(particles)),
                          np.zeros(len(particles)))
        return self._state(outcome, np.arange(len(particles)))

    def _acceptable(self, state: BeliefState) -> bool:
        """Whether a consistent end state may enter the tree (see :meth:`_acceptable_states`)."""
        return bool(self._acceptable_states(state.bits[None])[0])

    def _acceptable_states(self, bits: np.ndarray) -> np.ndarray:
        """
        Which of the contact states ``(P, NR, NW)`` may end an extension.

        Rejected: silent contacts (unless allowed), and pads wedged on a corner (touching two
        surfaces of one body), where the frictionless model cannot tell whether the pad hooks or
        slips off, so the executor's signature cannot be predicted.
        """
        acceptable = ~self.model.wedged_pads(bits)
        if not self.settings.allow_silent_contacts:
            acceptable &= ~self.model.has_silent_contact(bits)
        return acceptable

    def _groups(self, outcome: Outcome) -> list[np.ndarray]:
        """Particle indices grouped by full contact state."""
        keys = outcome.bits.reshape(len(outcome.configs), -1)
        _, inverse = np.unique(keys, axis=0, return_inverse=True)
        return [np.nonzero(inverse.ravel() == g)[0] for g in range(int(inverse.max()) + 1)]

    def _signature_keys(self, outcome: Outcome) -> np.ndarray:
        """One row per particle: sensed sides, plus the travel bin with proprioception."""
        return self._keys(outcome.sensed, outcome.travel)

    def _keys(self, sensed: np.ndarray, travel: np.ndarray) -> np.ndarray:
        keys = sensed.astype(np.int64)
        if self.settings.proprioception:
            bins = np.floor(travel / self.settings.travel_resolution).astype(np.int64)
            keys = np.column_stack([keys, bins])
        return keys

    def _add(self, parent: TreeNode, action: Action, state: BeliefState,
             siblings: list[SiblingBranch] | None = None,
             strategy: str = '') -> TreeNode:
        node = TreeNode(len(self.nodes), parent.id, action, state, siblings or [], strategy,
                        is_goal=self._in_goal(state))
        self.nodes.append(node)
        return node

    def _in_goal(self, state: BeliefState) -> bool:
        """
        Whether the belief is in the goal region less ``goal_margin``.

        The validation judges the plan in the full region.
        """
        margin = self.settings.goal_margin
        goal = self.problem.goal.shrunk(np.array([margin, margin,
                                                  margin / self.settings.rotation_radius]))
        inside = goal.contains(state.particles)
        return bool(inside.mean() >= goal.fraction - 1e-12)

    def _extend(self, node: TreeNode, action: Action) -> TreeNode | None:
        """
        Simulate ``action`` from ``node``.

        Add the resulting node, or return None when rejected.
        """
        outcome = self._simulate(node.state.particles, action, node.state.sensed,
                                 split=self.reactive)
        if outcome.stopped().any():
            if self._early_stop_reason == 'unacceptable':
                self.statistics.rejected_other += 1
            elif self.reactive:
                self.statistics.rejected_indistinguishable += 1
            else:
                self.statistics.rejected_inconsistent += 1
            return None
        if (not self._valid_outcome(outcome, action, node.state.sensed)
                or outcome.travel.mean() < self.settings.min_motion):
            self.statistics.rejected_other += 1
            return None
        groups = self._groups(outcome)
        keys = self._signature_keys(outcome)
        if len(groups) == 1 and not np.any(keys != keys[0]):
            state = self._state(outcome, groups[0])
            if not self._acceptable(state):
                self.statistics.rejected_other += 1
                return None
            return self._add(node, action, state)
        return self._extend_inconsistent(node, action, outcome, groups)

    def _extend_inconsistent(self, node: TreeNode, action: Action, outcome: Outcome,
                             groups: list[np.ndarray]) -> TreeNode | None:
        """CERRT rejects outcomes in several contact states or with several signatures."""
        self.statistics.rejected_inconsistent += 1
        return None


class ReactiveCerrtPlanner(CerrtPlanner):
    """Reactive CERRT: splits inconsistent outcomes into sibling states and merges them back."""

    name = 'rcerrt'
    reactive = True

    def _extend_inconsistent(self, node: TreeNode, action: Action, outcome: Outcome,
                             groups: list[np.ndarray]) -> TreeNode | None:
        keys = self._signature_keys(outcome)
        _, inverse = np.unique(keys, axis=0, return_inverse=True)
        inverse = inverse.ravel()
        siblings: list[BeliefState] = []
        for signature in range(int(inverse.max()) + 1):
            members = np.nonzero(inverse == signature)[0]
            states = outcome.bits[members].reshape(len(members), -1)
            if np.any(states != states[0]):
                self.statistics.rejected_indistinguishable += 1
                return None
            travel_bin = int(keys[members[0], -1]) if self.settings.proprioception else -1
            state = self._state(outcome, members, travel_bin)
            if not self._acceptable(state):
                self.statistics.rejected_other += 1
                return None
            siblings.append(state)
        if len(siblings) == 1:
            # Same signature, same state: the grouping by state differed only in silent bits.
            return self._add(node, action, siblings[0])
        members_of = [np.nonzero(inverse == signature)[0]
                      for signature in range(int(inverse.max()) + 1)]
        if self._confusable(outcome, members_of, keys):
            self.statistics.rejected_fragile_side += 1
            return None
        siblings = [self._refilled(node, action, sibling, node.state.particles[members])
                    for sibling, members in zip(siblings, members_of)]
        if min(len(s.particles) for s in siblings) < self.settings.min_sibling_particles:
            self.statistics.rejected_thin_sibling += 1
            return None
        self.statistics.splits += 1
        siblings.sort(key=lambda s: -len(s.particles))
        merged = self._merge_into_existing(siblings)
        if merged is None:
            merged = self._merge_into_new(siblings)
        if merged is None:
            self.statistics.failed_merges += 1
            return None
        state, branches, strategy = merged
        self.statistics.merges += sum(1 for b in branches if b.merge_action is not None
                                      and not b.reaches_goal)
        return self._add(node, action, state, branches, strategy)

    def _refilled(self, node: TreeNode, action: Action, sibling: BeliefState,
                  starts: np.ndarray) -> BeliefState:
        """
        Refill ``sibling`` to ``sibling_refill`` particles with start configurations that reach it.

        A sibling of a few particles says nothing about the starts that reach it, and its later
        checks would carry no margin. Configurations are drawn before the action around the
        particles that reached it (their spread, floored at ``refill_std``), simulated through the
        action, and kept when they end in the sibling's contact state and signature, as the
        replanner re-samples a belief consistent with an observation. The sibling is returned
        unchanged when too few candidates reach it or the refilled outcome would be rejected.
        """
        wanted = self.settings.sibling_refill
        if len(sibling.particles) >= wanted:
            return sibling
        floor = self.settings.refill_std * np.array(
            [1.0, 1.0, 1.0 / self.settings.rotation_radius])
        covariance = belief_covariance(starts) + np.diag(np.square(floor))
        candidates = sample_gaussian(belief_mean(starts), covariance,
                                     _REFILL_CANDIDATES * wanted, 2.0, self.rng)
        candidates = candidates[~self.model.in_collision(candidates)]
        if len(candidates) == 0:
            return sibling
        outcome = self._simulate(candidates, action, node.state.sensed)
        reaches = np.all(outcome.bits.reshape(len(candidates), -1)
                         == sibling.bits.reshape(1, -1), axis=1)
        reaches &= np.all(outcome.sensed == sibling.sensed, axis=1)
        reaches &= ~outcome.stopped()
        if self.settings.proprioception:
            bins = np.floor(outcome.travel / self.settings.travel_resolution).astype(np.int64)
            reaches &= bins == sibling.travel_bin
        missing = wanted - len(sibling.particles)
        members = np.nonzero(reaches)[0][:missing]
        self.statistics.refill_candidates += len(candidates)
        if len(members) < missing or not self._valid_outcome(outcome.take(members), action,
                                                             node.state.sensed):
            self.statistics.failed_refills += 1
            return sibling
        self.statistics.refills += 1
        refill = self._state(outcome, members, sibling.travel_bin)
        return replace(sibling, particles=np.concatenate([sibling.particles, refill.particles]))

    # ------------------------------------------------------------------ merging
    def _merge_actions(self, source: BeliefState, target: BeliefState) -> list[Action]:
        """
        Candidate actions taking ``source`` to ``target``.

        Guarded, slide, connect and variants.
        """
        goal = target.mean
        actions = [self._guarded_action(source, goal)]
        if source.in_contact:
            actions.append(self._slide_action(source, goal, press=0.5))
        actions.append(self._connect_action(source, goal, limit=False))
        while len(actions) < self.settings.merge_attempts:
            jitter = goal + self.rng.normal(0.0, 1.0, 3) * np.array([0.1, 0.1, 0.2])
            kind = self.rng.random()
            if source.in_contact and kind < 0.5:
                actions.append(self._slide_action(source, jitter,
                                                  press=float(self.rng.uniform(0.2, 1.5))))
            elif kind < 0.8:
                actions.append(self._guarded_action(source, jitter))
            else:
                actions.append(self._connect_action(source, jitter, limit=False))
        return actions[:self.settings.merge_attempts]

    def _consistent_result(self, source: BeliefState, action: Action,
                           target_bits: np.ndarray | None = None) -> BeliefState | None:
        """
        Simulate from ``source``; return the end state if every particle ends in one state.

        That state must be acceptable.

        Besides one contact state, every particle must sense the same (the executor checks it).
        With ``target_bits``, that state must be this one.
        """
        particles = source.particles
        outcome = self._simulate(particles, action, source.sensed, target_bits=target_bits)
        if outcome.stopped().any() or not self._valid_outcome(outcome, action, source.sensed):
            return None
        keys = outcome.bits.reshape(len(particles), -1)
        if np.any(keys != keys[0]) or np.any(self._signature_keys(outcome)
                                             != self._signature_keys(outcome)[0]):
            return None
        state = self._state(outcome, np.arange(len(particles)))
        return state if self._acceptable(state) else None

    def _merge_into_existing(
            self, siblings: list[BeliefState]
    ) -> tuple[BeliefState, list[SiblingBranch], str] | None:
        """Merge every secondary into a primary sibling (tried with the two largest as primary)."""
        for primary_index in range(min(2, len(siblings))):
            primary = siblings[primary_index]
            branches = [SiblingBranch(primary)]
            for index, secondary in enumerate(siblings):
                if index == primary_index:
                    continue
                branch = None
                for action in self._merge_actions(secondary, primary):
                    result = self._consistent_result(secondary, action, primary.bits)
                    if result is not None and np.array_equal(result.bits, primary.bits):
                        branch = SiblingBranch(secondary, action, result)
                        break
                if branch is None and self.settings.contingent_branches:
                    branch = self._contingent_branch(secondary)
                if branch is None:
                    break
                branches.append(branch)
            if len(branches) == len(siblings):
                merged_parts = [b.merged.particles for b in branches[1:] if not b.reaches_goal]
                particles = np.concatenate([primary.particles] + merged_parts)
                merged = BeliefState(particles, primary.bits.copy(), primary.sensed.copy(),
                                     primary.normals.copy(),
                                     primary.travel, forces=primary.forces)
                return merged, branches, 'existing'
        return None

    def _contingent_branch(self, sibling: BeliefState) -> SiblingBranch | None:
        """
        Return a branch that reaches the goal on its own.

        Beyond the paper, behind ``contingent_branches``.
        """
        goal = self.problem.goal.center
        candidates = [self._connect_action(sibling, goal, limit=False),
                      self._guarded_action(sibling, goal)]
        for action in candidates:
            result = self._consistent_result(sibling, action)
            if result is not None and self._in_goal(result):
                self.statistics.contingent_branches += 1
                return SiblingBranch(sibling, action, result, reaches_goal=True)
        return None

    def _merge_into_new(self,
                        siblings: list[BeliefState]) -> tuple[BeliefState, list[SiblingBranch],
                                                              str] | None:
        """Apply one common action to every sibling so that all end in one new contact state."""
        everything = np.concatenate([s.particles for s in siblings])
        union = BeliefState(everything, siblings[0].bits, siblings[0].sensed, siblings[0].normals,
                            forces=siblings[0].forces)
        for _ in range(self.settings.merge_attempts):
            target = union.mean + self.rng.normal(0.0, 1.0, 3) * np.array([0.5, 0.5, 0.3])
            if self.rng.random() < 0.5:
                action = self._guarded_action(union, target)
            else:
                # A press along the mean sibling normal, rotated into the world.
                reference = max(siblings, key=lambda s: s.in_contact)
                action = self._slide_action(reference, target,
                                            press=float(self.rng.uniform(0.2, 1.5)))
            results = []
            for sibling in siblings:
                result = self._consistent_result(sibling, action)
                if result is None or (results
                                      and not np.array_equal(result.bits, results[0].bits)):
                    results = []
                    break
                results.append(result)
            if results:
                particles = np.concatenate([r.particles for r in results])
                first = results[0]
                merged = BeliefState(particles, first.bits.copy(), first.sensed.copy(),
                                     first.normals.copy(),
                                     first.travel, forces=first.forces)
                branches = [SiblingBranch(s, action, r) for s, r in zip(siblings, results)]
                return merged, branches, 'new'
        return None


PLANNERS: dict[str, type[CerrtPlanner]] = {'cerrt': CerrtPlanner, 'rcerrt': ReactiveCerrtPlanner}


def make_planner(name: str, problem: Problem, settings: PlannerSettings | None = None,
                 seed: int | None = None) -> CerrtPlanner:
    """
    Create a planner by name (``cerrt`` or ``rcerrt``).

    Raises:
        ProblemError: (``UNKNOWN_PLANNER``) for any other name.
    """
    try:
        cls = PLANNERS[name]
    except KeyError:
        raise ProblemError('options.planner',
                           f'unknown planner {name!r} (known: {", ".join(PLANNERS)})',
                           'UNKNOWN_PLANNER') from None
    return cls(problem, settings, seed)
