"""Fault injection: killed stages, divergence, bad parameter files, bad CLI flags, topic garbage.

What the other suites do not already cover:

* a pass-through stage (noise node) SIGKILLed in the middle of a lockstep ``scripts/run_graph``
  run: bounded end, non-zero exit, the stage named, no process left behind (psutil);
* plant divergence from absurd (in-range) gains through ``scripts/run_graph``;
* ``--params-file`` with wrong types, a missing file and garbage YAML given to the nodes' ``main``;
* bad flags of ``run_graph``, ``analyze`` and ``tune`` (their ``main`` called in-process);
* garbage on the real (raw CDR) subscriptions of the plant in realtime mode and of the
  disturbance and noise nodes, in a private rclpy Context: rejected, counted in ``~/counters``,
  nothing forwarded or applied, the node still working afterwards;
* a recorder SIGKILLed mid-recording: ``scripts/analyze`` calls the bag truncated and
  ``scripts/analyze --salvage`` recovers every message the recorder had reported on disk.

Each test names the fault it injects and what the user must see.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

rclpy = pytest.importorskip('rclpy')
psutil = pytest.importorskip('psutil')
from arm_sim.disturbance_node import DisturbanceNode  # noqa: E402
from arm_sim.noise_node import NoiseNode  # noqa: E402
from arm_sim.plant_node import PlantNode  # noqa: E402
from fost_msgs.msg import NodeCounters  # noqa: E402
from fost_ros.qos import QOS_LATCHED  # noqa: E402
from fost_ros.runtime import make_executor  # noqa: E402
from fost_ros.stamps import encode_command  # noqa: E402
from fost_ros.testing import NodeHarness  # noqa: E402
from fost_study.graph_container import GraphOptions, plan_graph  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

pytestmark = pytest.mark.graph

ROOT = Path(__file__).resolve().parents[4]
SRC = ROOT / 'ros2_ws' / 'src'
RUN_GRAPH = ROOT / 'scripts' / 'run_graph'
INSTALL = ROOT / 'ros2_ws' / 'install'
JOINTS = ['joint1', 'joint2', 'joint3']
H_NS = 1_000_000
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)

needs_install = pytest.mark.skipif(
    not (INSTALL / 'arm_sim' / 'lib' / 'arm_sim' / 'noise_node').is_file(),
    reason='nodes not installed (run scripts/setup)')


def _load(name: str, path: Path) -> Any:
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def _kill_tree(procs: list[Any]) -> None:
    for p in procs:
        with contextlib.suppress(psutil.Error):
            p.kill()


def _run_graph_popen(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen([str(RUN_GRAPH), '--json', '--quiet', *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=os.environ, start_new_session=True)


def _finish(proc: subprocess.Popen[str], timeout: float) -> tuple[int, dict[str, Any], str]:
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        raise AssertionError(f'run_graph did not end within {timeout} s: {err[-2000:]}') from None
    lines = out.strip().splitlines()
    summary = json.loads(lines[-1]) if lines else {}
    return proc.returncode, summary, err


# ------------------------------------------------------------------------------ (a) killed stage
def _wait_sim_time(t_s: float, timeout: float) -> None:
    """Block until /clock (this run's domain) passes ``t_s``, at most ``timeout`` s."""
    from rosgraph_msgs.msg import Clock

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('fault_clock_watch', context=ctx)
    seen = [0.0]

    def on_clock(m: Clock) -> None:
        seen[0] = max(seen[0], m.clock.sec + 1e-9 * m.clock.nanosec)

    node.create_subscription(Clock, '/clock', on_clock, RELIABLE)
    ex = make_executor('single', context=ctx)
    ex.add_node(node)
    try:
        deadline = time.monotonic() + timeout
        while seen[0] < t_s and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        assert seen[0] >= t_s, f'/clock stayed at {seen[0]} s'
    finally:
        ex.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.shutdown(context=ctx)


@needs_install
def test_sigkilled_noise_stage_ends_run_naming_it() -> None:
    """SIGKILL of the noise node mid-run: run_graph exits 1 within 30 s, names it, no orphans."""
    proc = _run_graph_popen('--study', 'noise', '--magnitude', '0.01', '--duration', '60',
                            '--grace', '2', '--deployment', 'separate')
    kids: list[Any] = []
    try:
        parent = psutil.Process(proc.pid)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(kids) < 4:  # reference, noise, ctrl, plant
            time.sleep(0.2)
            kids = parent.children(recursive=True)
        assert len(kids) >= 4, [k.cmdline() for k in kids]
        noise = [k for k in kids if any('noise_node' in a for a in k.cmdline())]
        assert len(noise) == 1
        _wait_sim_time(0.2, 90.0)  # /clock past 0.2 s: the loop is running
        t_kill = time.monotonic()
        noise[0].send_signal(signal.SIGKILL)
        code, summary, err = _finish(proc, 30.0)
        elapsed = time.monotonic() - t_kill
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        _, alive = psutil.wait_procs(kids, timeout=5)
        _kill_tree(alive)
    assert not alive, f'orphans left: {[p.pid for p in alive]}'
    assert code == 1 and elapsed < 30.0, err[-2000:]
    assert 'Traceback' not in err
    assert 'noise exited with code -9 before the run ended' in summary['failure'], summary
    assert summary['nodes']['noise']['exit_code'] == -9
    print(f"killed noise: run_graph ended {elapsed:.2f} s later after {summary['steps']} steps; "
          f"other nodes' exit codes "
          f"{ {n: v['exit_code'] for n, v in summary['nodes'].items()} }", file=sys.stderr)


# ------------------------------------------------------------------------------ (b) divergence
@pytest.fixture(scope='module')
def diverged(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, dict[str, Any], str]:
    """Run 1 s of tracking with every gain at GAIN_MAX = 1e6 (in range, absurd)."""
    if not (INSTALL / 'arm_sim' / 'lib' / 'arm_sim' / 'plant_node').is_file():
        pytest.skip('nodes not installed (run scripts/setup)')
    gains = tmp_path_factory.mktemp('div') / 'absurd.yaml'
    row = '{kp: 1000000.0, kd: 1000000.0, kupd: 1000000.0, kupi: 1000000.0}'
    gains.write_text('fost_controller:\n  ros__parameters:\n'
                     + ''.join(f'    {j}: {row}\n' for j in JOINTS))
    proc = _run_graph_popen('--study', 'tracking', '--duration', '1', '--params-file',
                            str(gains), '--grace', '2')
    return _finish(proc, 60.0)


def test_divergence_fails_run_with_clear_message(diverged: tuple[int, dict, str]) -> None:
    """Absurd gains: the plant diverges, run_graph exits 1 with a FAILED line naming the cause."""
    code, summary, err = diverged
    assert code == 1 and summary['status'] == 'FAILED', err[-2000:]
    assert 'plant diverged at t =' in summary['failure'] and 'limit |qd|' in summary['failure']
    assert 'run_graph: FAILED: plant status FAILED: plant diverged' in err
    assert 'Traceback' not in err and 0 < summary['steps'] < 1000


def test_plant_process_exits_nonzero_after_divergence(diverged: tuple[int, dict, str]) -> None:
    """After FAILED (divergence) the plant process itself exits non-zero, as design.md says."""
    _, summary, _ = diverged
    assert summary['nodes']['plant']['exit_code'] not in (0, None)


# ------------------------------------------------------------------------------ (c) params files
_BAD_FILES = {  # id -> (module, node name, file text or None for a missing file, must mention)
    'noise-string-for-double': ('arm_sim.noise_node', 'noise', 'per: "abc"', 'per'),
    'noise-list-for-scalar': ('arm_sim.noise_node', 'noise', 'per: [1.0, 2.0]', 'per'),
    'noise-double-for-int': ('arm_sim.noise_node', 'noise', 'seed: 3.5', 'seed'),
    'noise-out-of-range': ('arm_sim.noise_node', 'noise', 'per: -1.0', 'per'),
    'plant-list-for-scalar': ('arm_sim.plant_node', 'plant', 'm3: [1.0]', 'm3'),
    'disturbance-string': ('arm_sim.disturbance_node', 'disturbance', 'input_amplitude: "x"',
                           'input_amplitude'),
    'controller-string-gain': ('fost_controller.controller_node', 'fost_controller',
                               'joint1:\n      kp: "abc"', 'kp'),
    'controller-string-busy-poll': ('fost_controller.controller_node', 'fost_controller',
                                    'busy_poll: "yes please"', 'busy_poll'),
    'garbage-yaml': ('arm_sim.noise_node', 'noise', 'per: [1.0,\n  seed: {{{', 'params file'),
    'missing-file': ('arm_sim.noise_node', 'noise', None, 'params file'),
}


def _call_main(tmp_path: Path, case: str) -> tuple[Any, str, float]:
    """Call the node's main with a --params-file; return (rc or exception, stderr, seconds)."""
    module, node, text, _ = _BAD_FILES[case]
    path = tmp_path / f'{case}.yaml'
    if text is not None:
        path.write_text(f'{node}:\n  ros__parameters:\n    {text}\n')
    main = importlib.import_module(module).main
    err = io.StringIO()
    t0 = time.monotonic()
    try:
        with contextlib.redirect_stderr(err):
            result: Any = main(['x', '--ros-args', '-r', f'__node:={node}', '--params-file',
                                str(path)])
    except Exception as exc:  # noqa: BLE001 - the observation under test
        result = exc
    finally:
        rclpy.try_shutdown()
    return result, err.getvalue(), time.monotonic() - t0


@pytest.mark.parametrize('case', sorted(_BAD_FILES))
def test_bad_params_file_refused_at_start(tmp_path: Path, case: str) -> None:
    """A bad --params-file stops the node at start, within 5 s, with the parameter/file named."""
    result, err, seconds = _call_main(tmp_path, case)
    assert seconds < 5.0
    assert result != 0 and result is not None  # never a silent start
    assert _BAD_FILES[case][3] in (str(result) + err)


@pytest.mark.parametrize('case', ['noise-string-for-double', 'controller-string-gain',
                                  'controller-string-busy-poll', 'noise-out-of-range',
                                  'garbage-yaml', 'missing-file'])
def test_bad_params_file_exit_2_one_line(tmp_path: Path, case: str) -> None:
    """A bad --params-file makes main() return 2 with one 'configuration error' line, no raise."""
    result, err, _ = _call_main(tmp_path, case)
    assert result == 2 and 'configuration error' in err


# ------------------------------------------------------------------------------ (d) CLI flags
@pytest.fixture(scope='module')
def cli() -> dict[str, Callable[[list[str]], int]]:
    """Return the mains of run_graph, tune (scripts/lib) and analyze, as functions of argv."""
    from fost_study.analysis.cli import main as analyze_main

    run_graph = importlib.import_module('fost_study.run_graph')
    tune = importlib.import_module('fost_study.tune')
    return {'run_graph': run_graph.main, 'tune': tune.main, 'analyze': analyze_main}


def _cli_call(cli: dict[str, Callable[[list[str]], int]], tool: str, argv: list[str],
              capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    try:
        code = cli[tool](argv)
    except SystemExit as exc:  # argparse errors
        code = exc.code if isinstance(exc.code, int) else 1
    return code, capsys.readouterr().err


_BAD_CLI = [
    ('run_graph', ['--study', 'bogus', '--dry-run'], 'invalid choice'),
    ('run_graph', ['--study', 'tracking', '--controller', 'bogus', '--dry-run'], 'invalid choice'),
    ('run_graph', ['--study', 'tracking', '--duration', '-1', '--dry-run'], '--duration'),
    ('run_graph', ['--study', 'tracking', '--duration', 'nan', '--dry-run'], '--duration'),
    ('run_graph', ['--study', 'mass', '--magnitude', '-5', '--dry-run'], 'out of range'),
    ('run_graph', ['--study', 'noise', '--magnitude', 'inf', '--dry-run'], 'out of range'),
    ('run_graph', ['--study', 'output_disturbance', '--magnitude', 'nan', '--dry-run'],
     'out of range'),
    ('run_graph', ['--study', 'tracking', '--params-file', '/nonexistent/g.yaml', '--dry-run'],
     'does not exist'),
    ('run_graph', ['--study', 'tracking', '--rt-priority', '200', '--dry-run'], '--rt-priority'),
    ('run_graph', ['--set', 'gl_memory=zero', '--dry-run'], 'gl_memory'),
    ('run_graph', ['--set', 'noise_hold=0.0015', '--dry-run'], 'multiple of h'),
    ('run_graph', ['--set', 'gl_memory=full', '--duration', '0', '--dry-run'], 'bounded run'),
    ('run_graph', ['--set', 'bogus=1', '--dry-run'], 'unknown key'),
    ('run_graph', ['--busy-poll', '--deployment', 'in_driver', '--dry-run'],
     'needs the controller in a process of its own'),
    ('run_graph', ['--pin-cpus=3', '--dry-run'], 'ignored explicit argument'),
    ('analyze', [], 'required'),
    ('analyze', ['/nonexistent/bag', '--out', '/nonexistent/out'], 'no such file'),
    ('tune', ['--controller', 'bogus', '--out', '/nonexistent/t.yaml'], 'invalid choice'),
    ('tune', ['--controller', 'fostfpid', '--out', '/nonexistent/t.yaml', '--duration', '-1'],
     'duration'),
    ('tune', ['--controller', 'fostfpid', '--out', '/nonexistent/t.yaml', '--optimizer',
              'cuckoo', '--iterations', '-1'], '--iterations'),
    ('tune', ['--controller', 'fostfpid', '--out', '/nonexistent/t.yaml', '--budget', '3'],
     '--budget'),
    ('tune', ['--controller', 'pid', '--out', '/tmp/t.yaml', '--duration', 'nan'], '--duration'),
    ('tune', ['--controller', 'pid', '--out', '/tmp/t.yaml', '--duration', '0.0105'],
     'duration'),
    ('tune', ['--controller', 'pid', '--out', '/tmp/t.yaml', '--seed', '-1'], '--seed'),
    ('tune', ['--controller', 'pid', '--out', '/tmp/t.yaml', '--workers', '0'], '--workers'),
    ('tune', ['--controller', 'pid', '--out', '/tmp/t.yaml', '--optimizer', 'de',
              '--generations', '0'], '--generations'),
    ('tune', ['--controller', 'computed_torque', '--out', '/proc/x/t.yaml'], 'cannot create'),
]


@pytest.mark.parametrize(('tool', 'argv', 'needle'), _BAD_CLI,
                         ids=[f'{t}:{" ".join(a)[:40]}' for t, a, _ in _BAD_CLI])
def test_bad_cli_flags_exit_2_with_message(cli: dict, tool: str, argv: list[str], needle: str,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    """An unknown choice, negative/NaN duration or out-of-range magnitude: exit 2, stderr line."""
    code, err = _cli_call(cli, tool, argv, capsys)
    assert code == 2 and needle in err and 'Traceback' not in err, err[-1500:]


def test_run_graph_rejects_noise_magnitude_beyond_node_range(
        cli: dict, capsys: pytest.CaptureFixture[str]) -> None:
    """--magnitude beyond the noise node's declared range (per <= 1000) is refused up front."""
    code, err = _cli_call(cli, 'run_graph', ['--study', 'noise', '--magnitude', '1e9',
                                             '--dry-run'], capsys)
    assert code == 2 and 'magnitude' in err


def test_run_graph_reading_reaches_every_process(cli: dict,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    """--set keys become node parameters, and the composed container gets the same --set."""
    argv = ['--study', 'noise', '--magnitude', '0.01', '--duration', '0.5', '--set',
            'gl_memory=full', '--set', 'noise_law=uniform_01', '--set', 'initial_state=zero',
            '--dry-run']
    code = cli['run_graph'](argv)
    out = capsys.readouterr().out
    assert code == 0
    for line in ('memory: 500', 'gl_scheme: blocked', 'law: uniform_01', 'initial_state: zero'):
        assert line in out, out
    code = cli['run_graph']([*argv, '--composed'])
    out = capsys.readouterr().out
    assert code == 0 and '--set gl_memory=full' in out and '--set noise_law=uniform_01' in out


def test_run_graph_rejects_negative_timeouts(cli: dict,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    """A negative --timeout is a usage error (exit 2), not a run that fails immediately."""
    code, err = _cli_call(cli, 'run_graph', ['--study', 'tracking', '--timeout', '-3',
                                             '--dry-run'], capsys)
    assert code == 2 and '--timeout' in err


# ------------------------------------------------------------------------------ (e) topic garbage
class Harness(NodeHarness):
    """The shared harness; it also follows each node's latched ~/counters."""

    def __init__(self) -> None:
        super().__init__('fault_test_helper')
        self.counters: dict[str, NodeCounters] = {}

    def add(self, cls: type, overrides: dict[str, Any] | None = None, **kw: Any) -> Any:
        """Create and spin a node of ``cls``; follow its latched ~/counters."""
        node = super().add(cls, overrides, **kw)
        name = node.get_name()
        self.helper.create_subscription(NodeCounters, f'/{name}/counters',
                                        lambda m, n=name: self.counters.__setitem__(n, m),
                                        QOS_LATCHED)
        return node

    def published_counters(self, node: Any) -> dict[str, int]:
        """Make ``node`` publish ~/counters now; return what the helper received."""
        node.publish_counters()
        stamp = time.monotonic()
        self.spin_until(lambda: False, 0.2)
        msg = self.counters.get(node.get_name())
        assert msg is not None, f'no ~/counters from {node.get_name()} ({stamp})'
        out = dict(zip(msg.names, (int(v) for v in msg.values), strict=True))
        out['__last_rejection'] = msg.last_rejection  # type: ignore[assignment]
        return out

@pytest.fixture
def harness() -> Iterator[Harness]:
    """Yield a fresh harness, closed at teardown."""
    h = Harness()
    yield h
    h.close()


def js(ns: int, pos: list[float], names: list[str] = JOINTS, vel: list[float] | None = None,
       eff: list[float] | None = None) -> JointState:
    """Return a JointState message object stamped ``ns``."""
    m = JointState(name=list(names), position=[float(v) for v in pos],
                   velocity=[float(v) for v in (vel if vel is not None else [0.0] * len(pos))],
                   effort=[float(v) for v in (eff if eff is not None else [0.0] * len(pos))])
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    return m


def _wait_matched(h: Harness, pubs: list[Any], subs: list[Any]) -> None:
    assert h.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs)
                        and all(s.get_publisher_count() > 0 for s in subs), 10.0)
    h.spin_until(lambda: False, 0.2)


# garbage joint states: (label, message, counter expected to grow)
def _garbage_states(k: int) -> list[tuple[str, JointState, str]]:
    ns = k * H_NS
    return [
        ('nan', js(ns, [math.nan, 0.0, 0.0]), 'rejected_nonfinite'),
        ('inf velocity', js(ns, [0.0, 0.0, 0.0], vel=[0.0, math.inf, 0.0]),
         'rejected_nonfinite'),
        ('huge', js(ns, [1e300, 0.0, 0.0]), 'rejected_nonfinite'),
        ('short', js(ns, [0.0, 0.0]), 'rejected_length'),
        ('names/positions mismatch', js(ns, [0.0, 0.0], names=JOINTS, vel=[0.0, 0.0, 0.0]),
         'rejected_length'),
        ('unknown name', js(ns, [0.0] * 3, names=['joint1', 'joint2', 'elbow']),
         'rejected_names'),
        ('duplicate name', js(ns, [0.0] * 3, names=['joint1', 'joint1', 'joint3']),
         'rejected_names'),
        ('missing name', js(ns, [0.0] * 2, names=['joint1', 'joint2']), 'rejected_names'),
        ('off grid', js(ns + 123, [0.0] * 3), 'rejected_offgrid'),
    ]


def test_disturbance_node_rejects_garbage_over_dds(harness: Harness) -> None:
    """Bad states/commands on the raw subscriptions are counted in ~/counters, never forwarded.

    The node's relative command topics are remapped as the graph's plan does.
    """
    h = harness
    spec = {s.name: s for s in plan_graph(GraphOptions('input_disturbance', 0.5,
                                                       all_stages=True))}['disturbance']
    node = h.add(DisturbanceNode, {'output_amplitude': 0.1, 'output_t_on': 0.0},
                 cli_args=spec.ros_args())
    out_js: list[JointState] = []
    out_cmd: list[Float64MultiArray] = []
    sub_js = h.helper.create_subscription(JointState, '/joint_states/disturbed', out_js.append,
                                          RELIABLE)
    sub_cmd = h.helper.create_subscription(Float64MultiArray,
                                           '/fost_controller/commands/disturbed',
                                           out_cmd.append, RELIABLE)
    pub_js = h.helper.create_publisher(JointState, '/joint_states', RELIABLE)
    pub_cmd = h.helper.create_publisher(Float64MultiArray, '/fost_controller/commands', RELIABLE)
    _wait_matched(h, [pub_js, pub_cmd], [sub_js, sub_cmd])
    for k in (0, 1):
        pub_js.publish(js(k * H_NS, [0.1, 0.2, 0.3]))
    assert h.spin_until(lambda: len(out_js) == 2)
    garbage = _garbage_states(2) + [
        ('backwards', js(0, [0.0] * 3), 'rejected_out_of_order'),
        ('future', js(10**18, [0.0] * 3), 'rejected_gap'),
    ]
    before = h.published_counters(node)
    for _, msg, _ in garbage:  # one at a time: the data path keeps the last 10 only
        pub_js.publish(msg)
        h.spin_until(lambda: False, 0.02)
    bad_cmds = [(encode_command([math.nan, 0.0, 0.0], 0), 'rejected_nonfinite'),
                (encode_command([0.0, 0.0], 0), 'rejected_length'),
                (encode_command([0.0] * 4, 0), 'rejected_length')]
    for msg, _ in bad_cmds:
        pub_cmd.publish(msg)
        h.spin_until(lambda: False, 0.02)
    want = sum(1 for _ in garbage) + len(bad_cmds)
    keys = sorted({key for *_, key in garbage} | {key for _, key in bad_cmds})
    def grown() -> int:
        return sum(node.counters.get(k, 0) - before.get(k, 0) for k in keys)

    assert h.spin_until(lambda: grown() == want, 5.0), (node.counters, before, want)
    after = h.published_counters(node)
    for key in keys:
        n = (sum(1 for *_, kk in garbage if kk == key) + sum(1 for _, kk in bad_cmds if kk == key))
        assert after.get(key, 0) - before.get(key, 0) == n, (key, after)
    assert after['__last_rejection']
    assert len(out_js) == 2 and not out_cmd  # nothing forwarded
    # still alive and in step: the next state and a command pass
    pub_js.publish(js(2 * H_NS, [0.1, 0.2, 0.3], names=['joint3', 'joint1', 'joint2']))
    pub_cmd.publish(encode_command([1.0, 2.0, 3.0], 2 * H_NS))
    assert h.spin_until(lambda: len(out_js) == 3 and len(out_cmd) == 1)


def test_noise_node_rejects_garbage_over_dds(harness: Harness) -> None:
    """Bad measurements and references are counted; no measured output; the node carries on."""
    h = harness
    node = h.add(NoiseNode, {'per': 0.01, 'seed': 3})
    out: list[JointState] = []
    sub = h.helper.create_subscription(JointState, '/joint_states/measured', out.append,
                                       RELIABLE)
    pub_y = h.helper.create_publisher(JointState, '/joint_states/disturbed', RELIABLE)
    pub_r = h.helper.create_publisher(JointState, '/reference', RELIABLE)
    _wait_matched(h, [pub_y, pub_r], [sub])
    for k in (0, 1):
        pub_r.publish(js(k * H_NS, [0.5, 0.5, 0.5], vel=[0.0] * 3, eff=[]))
        pub_y.publish(js(k * H_NS, [0.4, 0.4, 0.4]))
    assert h.spin_until(lambda: len(out) == 2)
    before = h.published_counters(node)
    garbage = _garbage_states(2)
    for _, msg, _ in garbage:  # one at a time: the data path keeps the last 10 only
        pub_y.publish(msg)
        h.spin_until(lambda: False, 0.02)
    for _, msg, _ in garbage:
        msg.effort = []
        pub_r.publish(msg)
        h.spin_until(lambda: False, 0.02)
    pub_y.publish(js(0, [0.0] * 3))  # backwards: waits unpaired, never emitted
    keys = sorted({key for *_, key in garbage})
    want = 2 * len(garbage)
    def grown() -> int:
        return sum(node.counters.get(k, 0) - before.get(k, 0) for k in keys)

    assert h.spin_until(lambda: grown() >= want, 5.0), node.counters
    h.spin_until(lambda: False, 0.2)
    after = h.published_counters(node)
    for key in keys:
        n = 2 * sum(1 for *_, kk in garbage if kk == key)
        assert after.get(key, 0) - before.get(key, 0) == n, key
    assert len(out) == 2, 'garbage produced a measurement'
    pub_r.publish(js(2 * H_NS, [0.5, 0.5, 0.5], eff=[]))
    pub_y.publish(js(2 * H_NS, [0.4, 0.4, 0.4]))
    assert h.spin_until(lambda: len(out) == 3)


def _rt_plant(h: Harness) -> tuple[Any, Any, list[JointState]]:
    node = h.add(PlantNode, {'mode': 'realtime', 'duration': 0.0, 'wait_for_subscribers': 1,
                             'republish_period': 5.0, 'stale_command_timeout': 30.0,
                             'command_timeout_policy': 'hold',
                             'commands_topic': '/fost_controller/commands'})
    states: list[JointState] = []
    sub = h.helper.create_subscription(JointState, '/joint_states', states.append,
                                       QoSProfile(depth=5000,
                                                  reliability=ReliabilityPolicy.RELIABLE))
    pub = h.helper.create_publisher(Float64MultiArray, '/fost_controller/commands', RELIABLE)
    _wait_matched(h, [pub], [sub])
    assert h.spin_until(lambda: len(states) >= 1)
    pub.publish(encode_command([1.0, -1.0, 0.5], 0))  # answers state 0: the loop starts
    assert h.spin_until(lambda: node.counters['accepted'] == 1 and len(states) > 20)
    return node, pub, states


def _tag_now(states: list[JointState]) -> int:
    s = states[-1].header.stamp
    return s.sec * 1_000_000_000 + s.nanosec


def test_realtime_plant_rejects_garbage_commands(harness: Harness) -> None:
    """Realtime: NaN/short/long/stale commands are counted and never replace the held one."""
    h = harness
    node, pub, states = _rt_plant(h)
    held = node._latest[0].copy()
    before = h.published_counters(node)
    tag = _tag_now(states)
    bad = [(encode_command([math.nan, 0.0, 0.0], tag), 'rejected_nonfinite'),
           (encode_command([math.inf, 0.0, 0.0], None), 'rejected_nonfinite'),
           (encode_command([0.0, 0.0], tag), 'rejected_length'),
           (encode_command([0.0] * 4, None), 'rejected_length'),
           (encode_command([9.0, 9.0, 9.0], 0), 'rejected_stale')]  # older than the held tag
    for msg, _ in bad:
        pub.publish(msg)
    keys = sorted({k for _, k in bad})
    assert h.spin_until(lambda: sum(node.counters.get(k, 0) - before.get(k, 0)
                                    for k in keys) == len(bad))
    after = h.published_counters(node)
    for key in keys:
        n = sum(1 for _, k in bad if k == key)
        assert after.get(key, 0) - before.get(key, 0) == n, (key, after)
    assert after.get('accepted', 0) == before.get('accepted', 0)
    assert (node._latest[0] == held).all()
    # a huge finite command is accepted and clipped to effort_limit (design: tau = clip(c))
    pub.publish(encode_command([1e300, -1e300, 0.0], _tag_now(states) + H_NS))
    assert h.spin_until(lambda: node.counters['accepted'] == before.get('accepted', 0) + 1)
    n = len(states)
    assert h.spin_until(lambda: len(states) > n + 5)
    assert max(abs(v) for v in states[-1].effort) == 200.0
    assert node.run_state == 0 and all(math.isfinite(v) for v in states[-1].position)


def test_realtime_plant_rejects_future_tag(harness: Harness) -> None:
    """A command tagged 1000 s ahead is rejected; the genuine next command is still applied."""
    h = harness
    node, pub, states = _rt_plant(h)
    before = dict(node.counters)
    pub.publish(encode_command([50.0, 50.0, 50.0], _tag_now(states) + 1000 * 10**9))
    h.spin_until(lambda: False, 0.1)
    pub.publish(encode_command([2.0, 2.0, 2.0], _tag_now(states)))
    h.spin_until(lambda: False, 0.1)
    assert node.counters['accepted'] == before.get('accepted', 0) + 1  # only the genuine one
    assert list(node._latest[0]) == [2.0, 2.0, 2.0]


# ------------------------------------------------------------------------------ (g) recorder kill
def test_recorder_sigkill_bag_detected_truncated(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    """SIGKILLed recorder: analyze says truncated (exit 2); --salvage recovers all 2000 on disk."""
    from builtin_interfaces.msg import Time
    from fost_study.analysis.cli import main as analyze_main
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rosbags.highlevel import AnyReader

    bag = tmp_path / 'bag'
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([str(SRC / 'fost_controller'), str(SRC / 'arm_sim'),
                                         env.get('PYTHONPATH', '')])
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    cfg = json.dumps({'controller': 'fostfpid', 'study': 'tracking', 'seed': 0})
    proc = subprocess.Popen([sys.executable, '-m', 'fost_study.recorder_node', '--ros-args',
                             '-p', f'output:={bag}', '-p', f"run_config:='{cfg}'"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('fault_rec_pub', context=ctx)
    progress: list[int] = []
    node.create_subscription(Time, '/recorder/progress',
                             lambda m: progress.append(m.sec * 10**9 + m.nanosec), RELIABLE)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    n = 2000
    sent = 0
    try:
        pub = node.create_publisher(JointState, '/joint_states',
                                    QoSProfile(depth=1000,
                                               reliability=ReliabilityPolicy.RELIABLE))
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()[1][-2000:]
            time.sleep(0.05)
        assert pub.get_subscription_count() > 0, 'recorder never subscribed'
        time.sleep(0.5)
        for k in range(n):
            pub.publish(js(k * H_NS, [k * 1e-3, 0.0, 0.0]))
            sent += 1
            if k % 100 == 99:  # flow control as a lockstep plant's: stay 500 ahead at most
                deadline = time.monotonic() + 30
                while ((not progress or progress[-1] < (k - 500) * H_NS)
                       and time.monotonic() < deadline):
                    executor.spin_once(timeout_sec=0.01)
        deadline = time.monotonic() + 30  # until the recorder reports the last one on disk
        while (not progress or progress[-1] < (n - 1) * H_NS) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
        executor.remove_node(node)
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    assert progress and progress[-1] == (n - 1) * H_NS, 'the recorder never reported it all'
    code = analyze_main([str(bag), '--out', str(tmp_path / 'out'), '--no-figures'])
    err = capsys.readouterr().err
    assert code == 2 and 'truncated' in err and str(bag) in err and 'Traceback' not in err, err
    assert '--salvage' in err
    fixed = tmp_path / 'fixed'
    assert analyze_main(['--salvage', str(bag), '--out', str(fixed)]) == 0
    out = capsys.readouterr().out
    with AnyReader([fixed]) as reader:
        conns = [c for c in reader.connections if c.topic == '/joint_states']
        heads = [reader.deserialize(raw, c.msgtype).header.stamp
                 for c, _t, raw in reader.messages(connections=conns)]
    stamps = [h.sec * 10**9 + h.nanosec for h in heads]
    with capsys.disabled():
        print(f'\nrecorder SIGKILL: sent {sent} joint states, salvaged {len(stamps)}; '
              f'analyze: {err.strip()}\n{out.strip()}')
    assert stamps == [k * H_NS for k in range(n)]
    assert f'/joint_states (sensor_msgs/msg/JointState): {n} ' in out
