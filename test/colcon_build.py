"""
The packaging test's colcon build, run beside the other tests.

The build takes about a minute of compiling (mostly the rosidl code generation of rcerrt_msgs)
and needs nothing from the tests, so ``conftest.py`` starts it as soon as a selected test asks
for it, niced so that the tests keep their share of the CPU, and the ``colcon_install`` fixture
waits for it. It builds as docs/install.md says:

    colcon build --base-paths <repo> <repo>/msg_schemas --build-base <tmp>/build
        --install-base <tmp>/install --cmake-args -DPython3_EXECUTABLE=<venv>/bin/python
        -DBUILD_TESTING=OFF
"""

from __future__ import annotations

import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import tempfile

REPO = Path(__file__).resolve().parent.parent
BUILD_TIMEOUT = 1200.0  # [s] the whole build, on a loaded machine
NICENESS = 10  # the build yields the CPU to the tests that run meanwhile


class ColconBuild:
    """
    A colcon build of this repository into a temporary directory of its own.

    Attributes:
        work: The directory holding the build, install and log bases and the build's output.
        command: The colcon command line.
    """

    def __init__(self) -> None:
        self.work = Path(tempfile.mkdtemp(prefix='rcerrt-colcon-'))
        colcon = Path(sys.prefix) / 'bin' / 'colcon'
        self.command = [
            str(colcon), '--log-base', str(self.work / 'log'), 'build',
            '--base-paths', str(REPO), str(REPO / 'msg_schemas'),
            '--build-base', str(self.work / 'build'),
            '--install-base', str(self.work / 'install'),
            '--event-handlers', 'console_direct-',
            '--cmake-args', f'-DPython3_EXECUTABLE={sys.executable}', '-DBUILD_TESTING=OFF',
        ]
        self._output = self.work / 'colcon.log'
        self._process: subprocess.Popen[bytes] | None = None

    def start(self) -> ColconBuild:
        """Start the build in a process group of its own; return self."""
        colcon = Path(self.command[0])
        if not colcon.exists():
            return self
        env = dict(os.environ)
        env['AMENT_PREFIX_PATH'] = sys.prefix
        env['CMAKE_PREFIX_PATH'] = sys.prefix
        env['PATH'] = os.pathsep.join([str(colcon.parent), env.get('PATH', '')])
        with self._output.open('wb') as output:
            self._process = subprocess.Popen(
                ['nice', '-n', str(NICENESS), *self.command], env=env, cwd=self.work,
                stdout=output, stderr=subprocess.STDOUT, start_new_session=True)
        return self

    def wait(self) -> Path:
        """
        Wait for the build to end; return the install base.

        Raises:
            AssertionError: when colcon is missing, or the build failed or took too long
                (with its output).
        """
        if self._process is None:
            raise AssertionError(f'colcon is not installed in {sys.prefix} (make venv installs '
                                 'it)')
        try:
            code = self._process.wait(timeout=BUILD_TIMEOUT)
        except subprocess.TimeoutExpired:
            self._kill()
            code = None
        output = self._output.read_text(errors='replace')
        assert code == 0, f'{" ".join(self.command)} ended with {code}\n{output}'
        return self.work / 'install'

    def stop(self) -> None:
        """Kill the build if it still runs, and remove its directory."""
        self._kill()
        shutil.rmtree(self.work, ignore_errors=True)

    def _kill(self) -> None:
        """Kill whatever runs in the build's process group (colcon, cmake, the compilers)."""
        if self._process is None:
            return
        try:
            os.killpg(self._process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self._process.wait()
