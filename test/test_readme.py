"""
The documentation stays true: the README's commands and example, the links of every page.

README.md is a user's document, so every command in it must work. Its ROS-free Python example and
its ``python -m rcerrt_ros plan``/``render`` commands run for real; its commander example needs
running nodes, so it is checked for the names it uses (imports, methods and their keyword
arguments, enum members) against the real classes; ``make`` targets and the other
``python -m rcerrt_ros`` commands are checked against the Makefile and the real argument parser
without running them (``make demo`` and ``make test`` are what the demo and this suite are).
The ``ros2`` and ``colcon`` commands need a ROS install, so they are checked for the names they
use: launch files and their arguments, executables, services, actions and topics with their
types (read from the node code), and the request fields (set on the real message). A command of
a kind this file does not know fails the test, so a new command gets a check. Every relative
link (and anchor) in README.md and the other Markdown pages points to something that exists,
and docs/ros-interface.md names every parameter, topic, service and action of the nodes.
"""

from __future__ import annotations

import argparse
import ast
from collections.abc import Iterator
import importlib
import inspect
from pathlib import Path
import re
import shlex
import subprocess
import sys
from typing import Any

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
README = REPO / 'README.md'
INTERFACE_DOC = REPO / 'docs' / 'ros-interface.md'
NODE_SOURCES = {
    'planner': 'planner_node.py',
    'gripper_sim': 'gripper_sim_node.py',
    'executor': 'executor_node.py',
}
#: Markdown pages whose links are checked.
PAGES = [
    README, *sorted((REPO / 'docs').glob('*.md')), REPO / 'benchmarks' / 'results' / 'README.md',
    REPO / 'test' / 'README.md', REPO / 'launch' / 'README.md',
]
#: The README's limits: a short page a newcomer reads, with lines a terminal shows whole.
MAX_README_BYTES = 12 * 1024
MAX_LINE = 100
#: A token that looks like an abbreviated or full commit hash (hex with a letter and a digit).
COMMIT_HASH = re.compile(r'\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b')
#: Workspace commands of the colcon route that need no check beyond their form.
PLAIN_SHELL = {
    ('source', '/opt/ros/jazzy/setup.bash'), ('source', 'install/setup.bash'), ('cd', '~/ws'),
}
#: Inline commands in the README's prose (`...` spans) that are checked like block commands.
INLINE_COMMAND = re.compile(r'`((?:ros2|make|python -m rcerrt_ros) [^`]+)`')
#: The ``python -m rcerrt_ros`` subcommands of the README that the tests run (quick ones).
RUN_FOR_REAL = ('plan', 'render')
#: Node entity constructors: call name -> (kind, index of the type argument).
ENTITY_CALLS = {
    'create_service': ('service', 0), 'create_publisher': ('publisher', 0),
    'create_subscription': ('subscription', 0), 'ActionServer': ('action', 1),
}
#: Parameters every node has without declaring them, which a config file may set.
STANDARD_PARAMETERS = {'use_sim_time'}
#: The methods of RcerrtCommander the README's commander example must show.
COMMANDER_CALLS = {'wait_until_ready', 'compute_plan', 'wait_for_task', 'execute_plan'}
#: Methods whose ``**kwargs`` set fields of a message: method -> interface of those fields.
KEYWORD_FIELDS = {'compute_plan': 'rcerrt_msgs/msg/PlannerOptions'}

if not README.exists():
    pytest.skip('README.md is not next to this test (installed tests)', allow_module_level=True)


# ---------------------------------------------------------------------------------- reading

def without_code(text: str) -> str:
    """Markdown text without its fenced code blocks."""
    return re.sub(r'^```.*?^```', '', text, flags=re.M | re.S)


def code_blocks(path: Path) -> list[tuple[str, str]]:
    """(language, text) of every fenced code block of a Markdown file."""
    text = path.read_text(encoding='utf-8')
    blocks = re.finditer(r'^```(\w*)\n(.*?)^```', text, re.M | re.S)
    return [(m.group(1), m.group(2)) for m in blocks]


def shell_lines(block: str) -> Iterator[str]:
    """Yield the command lines of a shell block, continuation lines joined."""
    pending = ''
    for line in block.splitlines():
        if line.rstrip().endswith('\\'):
            pending += line.rstrip()[:-1] + ' '
            continue
        line = pending + line
        pending = ''
        if line.strip() and not line.lstrip().startswith('#'):
            yield line


def python_examples(with_nodes: bool) -> list[str]:
    """Return the README's Python blocks that need running nodes (import rclpy), or the others."""
    blocks = [block for language, block in code_blocks(README) if language == 'python']
    return [block for block in blocks
            if bool(re.search(r'^import rclpy$', block, re.M)) is with_nodes]


def readme_commands() -> list[str]:
    """Every command line of the README's bash blocks, in order, then its inline commands."""
    lines = [line for language, block in code_blocks(README) if language == 'bash'
             for line in shell_lines(block)]
    return lines + INLINE_COMMAND.findall(without_code(README.read_text(encoding='utf-8')))


def anchors(path: Path) -> set[str]:
    """Return GitHub's heading anchors of a Markdown file (no code blocks, duplicates numbered)."""
    text = without_code(path.read_text(encoding='utf-8'))
    seen: dict[str, int] = {}
    result = set()
    for heading in re.findall(r'^#{1,6} +(.+?) *$', text, re.M):
        slug = re.sub(r'[^\w\- ]', '', heading.strip().lower()).replace(' ', '-')
        count = seen.get(slug, 0)
        seen[slug] = count + 1
        result.add(slug if count == 0 else f'{slug}-{count}')
    return result


def _name_pattern(node: ast.expr, constants: dict[str, str]) -> str | None:
    """
    Return a regex for a ROS name given as a string, a module constant or an f-string.

    A placeholder of an f-string matches one token.
    """
    if isinstance(node, ast.Name) and node.id in constants:
        return re.escape(constants[node.id])
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return re.escape(node.value)
    if isinstance(node, ast.JoinedStr):
        return ''.join(re.escape(part.value) if isinstance(part, ast.Constant) else '[^/]+'
                       for part in node.values)
    return None


def _string_constants(tree: ast.Module) -> dict[str, str]:
    """Return the module-level ``NAME = 'text'`` assignments of a module."""
    return {target.id: statement.value.value for statement in tree.body
            if isinstance(statement, ast.Assign) and isinstance(statement.value, ast.Constant)
            and isinstance(statement.value.value, str)
            for target in statement.targets if isinstance(target, ast.Name)}


def _imported_types(tree: ast.Module) -> dict[str, str]:
    """Local name -> interface name (``pkg/msg/Name``) of a module's ``from pkg.msg import``."""
    types = {}
    for statement in ast.walk(tree):
        if isinstance(statement, ast.ImportFrom) and (statement.module or '').count('.') == 1:
            for alias in statement.names:
                package = statement.module.replace('.', '/')
                types[alias.asname or alias.name] = f'{package}/{alias.name}'
    return types


def node_interfaces() -> dict[str, dict[str, list]]:
    """
    Per node: its parameters and its (kind, name pattern, type) entities.

    The parameters are its table's (the node declares them with ``declare_table``, checked in
    ``test_parameters.py``); the entities come from its source.
    """
    from rcerrt_ros.parameters import TABLES

    result = {}
    for node_name, filename in NODE_SOURCES.items():
        tree = ast.parse((REPO / 'rcerrt_ros' / 'nodes' / filename).read_text(encoding='utf-8'))
        types, constants = _imported_types(tree), _string_constants(tree)
        parameters = [spec.name for spec in TABLES[node_name].specs]
        entities = []
        for call in (n for n in ast.walk(tree) if isinstance(n, ast.Call)):
            func = call.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, 'id', '')
            if name in ENTITY_CALLS:
                kind, index = ENTITY_CALLS[name]
                type_node, pattern = call.args[index], _name_pattern(call.args[index + 1],
                                                                     constants)
                if isinstance(type_node, ast.Name) and pattern is not None:
                    entities.append((kind, pattern, types.get(type_node.id, type_node.id)))
        result[node_name] = {'parameters': parameters, 'entities': entities}
    return result


def offered(kind: str, name: str, type_name: str | None = None) -> bool:
    """Whether some node offers ``kind`` ``name`` (of ``type_name`` when given)."""
    return any(k == kind and re.fullmatch(pattern, name) and type_name in (None, t)
               for node in node_interfaces().values() for k, pattern, t in node['entities'])


def cli_parser() -> argparse.ArgumentParser:
    """
    Return the parser of ``python -m rcerrt_ros``.

    Built as :func:`rcerrt_ros.cli.main` builds it.
    """
    from rcerrt_ros import cli
    cli.register_subcommands()
    parser = argparse.ArgumentParser(prog='python -m rcerrt_ros')
    commands = parser.add_subparsers(dest='command', required=True)
    for name, (help_text, configure, _) in cli.SUBCOMMANDS.items():
        configure(commands.add_parser(name, help=help_text))
    return parser


def check_cli_arguments(arguments: list[str]) -> None:
    """Fail unless ``python -m rcerrt_ros <arguments>`` parses (``--help`` exits 0)."""
    try:
        cli_parser().parse_args(arguments)
    except SystemExit as error:
        if error.code != 0:
            pytest.fail(f'python -m rcerrt_ros {shlex.join(arguments)} does not parse '
                        f'(exit {error.code})')


def check_fields(message: Any, values: dict, path: str = '') -> None:
    """Set every field of ``values`` on ``message`` (recursively); fails on an unknown field."""
    fields = message.get_fields_and_field_types()
    for key, value in values.items():
        assert key in fields, f'{path}{key}: no field of {type(message).__name__} ({list(fields)})'
        if isinstance(value, dict):
            check_fields(getattr(message, key), value, f'{path}{key}.')
        else:
            setattr(message, key, value)


def interface(type_name: str) -> Any:
    """Return the class of an interface named like ``rcerrt_msgs/srv/ComputePlan``."""
    package, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def launch_arguments(path: Path) -> dict[str, list[str] | None]:
    """Return the declared arguments of a launch file and their choices (None: any value)."""
    arguments = {}
    for call in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
        if isinstance(call, ast.Call) and getattr(call.func, 'id', '') == 'DeclareLaunchArgument':
            choices = [ast.literal_eval(k.value) for k in call.keywords if k.arg == 'choices']
            arguments[call.args[0].value] = choices[0] if choices else None
    return arguments


# ---------------------------------------------------------------------------------- checks

def check_ros2(line: str, words: list[str]) -> None:
    """Check the names a ``ros2`` command uses against the package."""
    verb = words[1]
    if verb == 'launch':
        assert words[2] == 'rcerrt_ros', line
        path = REPO / 'launch' / words[3]
        assert path.is_file(), f'{line}: no launch/{words[3]}'
        declared = launch_arguments(path)
        for name, value in re.findall(r'(\w+):=(\S+)', line):  # also those in a comment
            assert name in declared, f'{line}: {words[3]} declares no argument {name!r}'
            assert declared[name] is None or value in declared[name], f'{line}: {name}'
    elif verb == 'run':
        assert words[2] == 'rcerrt_ros', line
        setup = (REPO / 'setup.py').read_text(encoding='utf-8')
        assert f"'{words[3]} = rcerrt_ros." in setup, f'{line}: setup.py installs no {words[3]!r}'
    elif verb in ('service', 'action'):
        assert words[2] == {'service': 'call', 'action': 'send_goal'}[verb], line
        name, type_name, request = [w for w in words[3:] if not w.startswith('-')]
        assert offered(verb, name, type_name), f'{line}: no node offers {verb} {name} {type_name}'
        message_class = interface(type_name)
        message = message_class.Request() if verb == 'service' else message_class.Goal()
        check_fields(message, yaml.safe_load(request))
    elif verb == 'topic':
        assert words[2] == 'echo', line
        assert offered('publisher', words[3]), f'{line}: no node publishes {words[3]}'
    else:
        pytest.fail(f'{line}: test_readme.py has no check for ros2 {verb}')


def check_make(line: str, words: list[str]) -> None:
    """Check that the targets exist in the Makefile, and ARGS and PYTEST_ARGS name real ones."""
    makefile = (REPO / 'Makefile').read_text(encoding='utf-8')
    phony = re.search(r'^\.PHONY:(.*)$', makefile, re.M).group(1).split()
    targets = [w for w in words[1:] if '=' not in w]
    for target in targets:
        assert target in phony and re.search(rf'^{target}:', makefile, re.M), f'{line}: {target}'
    for word in (w for w in words[1:] if '=' in w):
        variable, value = word.split('=', 1)
        if variable == 'ARGS':
            assert targets in (['demo'], ['bench']), f'{line}: ARGS goes to demo or bench'
            check_cli_arguments([targets[0], *shlex.split(value)])
        elif variable == 'PYTEST_ARGS':
            for path in (w for w in shlex.split(value) if w.startswith('test/')):
                assert (REPO / path.split('::')[0]).is_file(), f'{line}: no {path}'
        else:
            pytest.fail(f'{line}: the Makefile takes no variable {variable}')


def check_colcon(line: str, words: list[str]) -> None:
    """``colcon build --base-paths`` names this repository's two package folders in ``src/``."""
    assert words[1:3] == ['build', '--base-paths'], line
    for path in words[3:]:
        assert path.startswith('src/rcerrt_ros'), f'{line}: {path} is not this repository'
        folder = REPO / path.removeprefix('src/rcerrt_ros').lstrip('/')
        assert (folder / 'package.xml').is_file(), f'{line}: no package in {path}'


def check_pip(line: str, words: list[str]) -> None:
    """Check that a ``pip install name==version`` pins what constraints.txt pins."""
    assert words[1] == 'install', line
    pins = (REPO / 'constraints.txt').read_text(encoding='utf-8').split()
    for requirement in words[2:]:
        assert requirement in pins, f'{line}: {requirement} is not the pin of constraints.txt'


def check_python(line: str, words: list[str]) -> None:
    """``python -m rcerrt_ros ...`` parses with the real command line."""
    assert words[1:3] == ['-m', 'rcerrt_ros'], f'{line}: only python -m rcerrt_ros is checked'
    check_cli_arguments(words[3:])


CHECKS = {'ros2': check_ros2, 'make': check_make, 'colcon': check_colcon, 'pip': check_pip,
          'python': check_python, '.venv/bin/python': check_python}


# ---------------------------------------------------------------------------------- tests

def test_the_readme_is_short_with_short_lines_and_no_commit_hashes() -> None:
    text = README.read_text(encoding='utf-8')
    assert len(text.encode('utf-8')) <= MAX_README_BYTES
    long_lines = [n for n, line in enumerate(text.splitlines(), 1) if len(line) > MAX_LINE]
    assert long_lines == [], f'README.md lines longer than {MAX_LINE} characters'
    assert COMMIT_HASH.findall(text) == []


def test_every_readme_command_is_of_a_known_kind_and_names_what_exists() -> None:
    commands = readme_commands()
    assert len(commands) >= 10
    for line in commands:
        words = shlex.split(line, comments=True)
        if words[0] in CHECKS:
            CHECKS[words[0]](line, words)
        else:
            assert tuple(words) in PLAIN_SHELL, f'{line}: test_readme.py has no check for it'


def test_the_readme_ros2_commands_cover_launch_run_service_action_and_topic() -> None:
    verbs = {shlex.split(line)[1] for line in readme_commands() if line.startswith('ros2 ')}
    assert {'launch', 'run', 'service', 'action', 'topic'} <= verbs


class _Example:
    """A README example run as a subprocess in a folder of its own."""

    def __init__(self, command: list[str], folder: Path) -> None:
        self.command, self.folder = command, folder
        self.process = subprocess.Popen(command, cwd=folder, stdout=subprocess.PIPE,
                                        stderr=subprocess.STDOUT, text=True)
        self._output: str | None = None

    def finish(self, timeout: float = 300.0) -> subprocess.CompletedProcess:
        """Wait for the example to end (killed after ``timeout`` s) and return its result."""
        if self._output is None:
            try:
                self._output, _ = self.process.communicate(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self._output = self.process.communicate()[0] + f'\n(killed after {timeout} s)'
        return subprocess.CompletedProcess(self.command, self.process.returncode, self._output,
                                           '')

    def stop(self) -> None:
        """Kill the example if it still runs."""
        if self.process.poll() is None:
            self.process.kill()
            self.process.communicate()


@pytest.fixture(scope='module')
def planning_examples(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, _Example]]:
    """
    Start the README's Python planning example and its ``plan`` command side by side.

    Each plans the default scenario for about a minute, on a core of its own where there are two.
    """
    blocks = python_examples(with_nodes=False)
    assert len(blocks) == 1
    examples = {'python': _Example([sys.executable, '-P', '-c', blocks[0]],
                                   tmp_path_factory.mktemp('python_example'))}
    plan_command = ['.venv/bin/python', '-m', 'rcerrt_ros', 'plan']
    commands = [line for line in readme_commands()
                if shlex.split(line, comments=True)[:4] == plan_command]
    assert len(commands) == 1, commands
    words = shlex.split(commands[0], comments=True)
    examples['plan'] = _Example([sys.executable, '-P', '-m', 'rcerrt_ros', *words[3:]],
                                tmp_path_factory.mktemp('plan_command'))
    yield examples
    for example in examples.values():
        example.stop()


def test_the_readme_python_example_plans_and_saves_a_plan(
        planning_examples: dict[str, _Example]) -> None:
    example = planning_examples['python']
    result = example.finish()
    tmp_path = example.folder
    assert result.returncode == 0, result.stdout
    assert result.stdout.splitlines()[0] == 'EXACT_SOLUTION', result.stdout
    assert 'branch points' in result.stdout
    assert (tmp_path / 'plan.json').is_file()


def _imported_names(tree: ast.Module) -> dict[str, Any]:
    """Local name -> object of every import of an example; fails on a name that does not exist."""
    names: dict[str, Any] = {}
    for statement in ast.walk(tree):
        if isinstance(statement, ast.Import):
            for alias in statement.names:
                names[alias.asname or alias.name] = importlib.import_module(alias.name)
        elif isinstance(statement, ast.ImportFrom):
            module = importlib.import_module(statement.module)
            for alias in statement.names:
                assert hasattr(module, alias.name), f'{statement.module} has no {alias.name}'
                names[alias.asname or alias.name] = getattr(module, alias.name)
    return names


def _check_method_call(cls: type, call: ast.Call) -> None:
    """
    Check that the method exists on ``cls`` and takes the call's arguments.

    ``**kwargs`` fields exist too.
    """
    name = call.func.attr
    assert hasattr(cls, name), f'{cls.__name__} has no method {name}'
    signature = inspect.signature(getattr(cls, name))
    keywords = {k.arg: None for k in call.keywords}
    try:
        bound = signature.bind(None, *[None] * len(call.args), **keywords)
    except TypeError as error:
        pytest.fail(f'{ast.unparse(call)}: {error}')
    extra = [arguments for parameter, arguments in bound.arguments.items()
             if signature.parameters[parameter].kind is inspect.Parameter.VAR_KEYWORD]
    if extra and name in KEYWORD_FIELDS:
        fields = interface(KEYWORD_FIELDS[name])().get_fields_and_field_types()
        assert set(extra[0]) <= set(fields), (
            f'{name}: {sorted(extra[0])} not all in {KEYWORD_FIELDS[name]}')


def test_the_readme_commander_example_uses_methods_and_names_that_exist() -> None:
    blocks = python_examples(with_nodes=True)
    assert len(blocks) == 1
    tree = ast.parse(blocks[0])
    names = _imported_names(tree)
    instances = {target.id: names[node.value.func.id] for node in ast.walk(tree)
                 if isinstance(node, ast.Assign) and isinstance(node.value, ast.Call)
                 and isinstance(node.value.func, ast.Name)
                 and isinstance(names.get(node.value.func.id), type)
                 for target in node.targets if isinstance(target, ast.Name)}
    called = set()
    for node in ast.walk(tree):
        if not isinstance(node, ast.Attribute) or not isinstance(node.value, ast.Name):
            continue
        owner = node.value.id
        if owner in instances:
            continue  # checked as calls below
        if owner in names:
            assert hasattr(names[owner], node.attr), f'{owner} has no {node.attr}'
    for call in (n for n in ast.walk(tree) if isinstance(n, ast.Call)
                 and isinstance(n.func, ast.Attribute)):
        if isinstance(call.func.value, ast.Name) and call.func.value.id in instances:
            _check_method_call(instances[call.func.value.id], call)
            called.add(call.func.attr)
    assert COMMANDER_CALLS <= called, f'the commander example calls {sorted(called)}'


def test_the_readme_plan_and_render_commands_run(planning_examples: dict[str, _Example]) -> None:
    planning = planning_examples['plan']
    tmp_path = planning.folder
    ran = []
    for line in readme_commands():
        words = shlex.split(line, comments=True)
        if words[:3] == ['.venv/bin/python', '-m', 'rcerrt_ros'] and words[3] in RUN_FOR_REAL:
            if words[3] == 'plan':
                result = planning.finish()
            else:
                result = subprocess.run([sys.executable, '-P', '-m', 'rcerrt_ros', *words[3:]],
                                        cwd=tmp_path, capture_output=True, text=True,
                                        timeout=300)
            assert result.returncode == 0, f'{line}\n{result.stdout}{result.stderr}'
            ran.append(words[3])
    assert ran == ['plan', 'render']
    assert (tmp_path / 'plan.json').is_file() and (tmp_path / 'plan.png').stat().st_size > 0


@pytest.mark.parametrize('page', PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_every_relative_link_points_to_an_existing_file_and_heading(page: Path) -> None:
    text = without_code(page.read_text(encoding='utf-8'))
    broken = []
    for target in re.findall(r'!?\[[^\]]*\]\(([^)\s]+)\)', text):
        if re.match(r'[a-z]+:', target):
            continue
        path, _, anchor = target.partition('#')
        resolved = (page.parent / path).resolve() if path else page
        if not resolved.exists():
            broken.append(f'{target}: no such file')
        elif anchor and resolved.suffix == '.md' and anchor not in anchors(resolved):
            broken.append(f'{target}: no heading with that anchor')
    assert broken == []


def test_the_ros_interface_page_names_every_parameter_topic_service_and_action() -> None:
    text = INTERFACE_DOC.read_text(encoding='utf-8')
    sections = dict(re.findall(r'^### (\w+)\n(.*?)(?=^##)', text, re.M | re.S))
    names = set(re.findall(r'`(/[\w/]+)`', text))
    for node_name, node in node_interfaces().items():
        assert node['parameters'], node_name
        section = sections.get(node_name, '')
        undocumented = [p for p in node['parameters'] if f'| `{p}` |' not in section]
        assert undocumented == [], f'{node_name} parameters missing in docs/ros-interface.md'
        for kind, pattern, type_name in node['entities']:
            assert any(re.fullmatch(pattern, name) for name in names), f'{kind} {pattern}'
            assert kind == 'subscription' or f'`{type_name}`' in text, f'{type_name} of {pattern}'


def test_each_node_declares_exactly_the_parameters_of_its_config_file() -> None:
    for node_name, node in node_interfaces().items():
        config_file = REPO / 'config' / f'{node_name}.yaml'
        config = yaml.safe_load(config_file.read_text(encoding='utf-8'))
        own = sorted(set(config[node_name]['ros__parameters']) - STANDARD_PARAMETERS)
        assert own == sorted(node['parameters'])


def test_the_demo_sets_only_parameters_the_executor_declares() -> None:
    from rcerrt_ros.cli.demo import configure_demo_parser, executor_parameters
    parser = argparse.ArgumentParser()
    configure_demo_parser(parser)
    config = yaml.safe_load((REPO / 'config' / 'executor.yaml').read_text(encoding='utf-8'))
    declared = set(config['executor']['ros__parameters']) | STANDARD_PARAMETERS
    default = executor_parameters(parser.parse_args([]))
    assert set(default) <= declared and default['replan_max_iterations'] == 0
    asked = executor_parameters(parser.parse_args(['--replan-budget', '12',
                                                   '--replan-iterations', '900']))
    assert (asked['replan_time_budget'], asked['replan_max_iterations']) == (12.0, 900)
    with pytest.raises(SystemExit):
        parser.parse_args(['--replan-iterations', '-1'])


@pytest.mark.parametrize('definition', ['srv/ComputePlan.srv', 'action/ComputePlan.action',
                                        'action/ExecutePlan.action'])
def test_the_ros_interface_page_lists_every_result_code(definition: str) -> None:
    source = (REPO / 'msg_schemas' / definition).read_text(encoding='utf-8')
    codes = re.findall(r'^uint16 (\w+)=(\d+)', source, re.M)
    assert codes, definition
    text = INTERFACE_DOC.read_text(encoding='utf-8')
    assert [f'{name}={value}' for name,
            value in codes if f'| `{name}` ({value}) |' not in text] == []
