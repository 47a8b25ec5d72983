"""The whole node graph against the offline simulator, in one process and across processes.

The reference is ``simulate(gains, case, engine='classes')`` (the step-by-step loop over the
core classes the nodes adapt). A lockstep run of the graph must equal it to 1e-9 rad (theta) and
1e-9 N*m (applied torque, the effort of state k+1):

* in-process: the nodes of :func:`fost_study.graph_container.plan_graph` built in this
  process with ``--intra-process`` wiring (``build_nodes``), captured through an Outlet sink;
* across processes: ``scripts/run_graph`` in each deployment (``split``, the default: the
  plant and its stages in one process wired in-process, the controller in another;
  ``separate``: each node its own process; ``composed``), with ``/joint_states`` captured by a
  subscriber in this process (``--extra-subscribers 1`` makes the plant wait for it).

Cases: tracking, an input disturbance (t >= 2 s, so that run is 2.1 s), an output disturbance
(t >= 1 s), sensor noise, the mass study, and the loop-delay study (d = 1 and 5 steps in one
process, d = 1 across processes: the plant's ``command_delay``). The real-time mode runs 2 s
and reports its
figures (not held to the targets here: those are ``scripts/bench_graph``'s).
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from fost_msgs.msg import RunStatus  # noqa: E402
from fost_ros.cdr import JointStateCodec  # noqa: E402
from fost_ros.runtime import make_executor  # noqa: E402
from fost_study.graph_container import (  # noqa: E402
    GraphOptions,
    build_nodes,
    params_yaml,
    plan_graph,
)
from fost_study.simulator import (  # noqa: E402
    DEFAULT_GAINS,
    EpisodeResult,
    StudyCase,
    simulate,
)
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

pytestmark = pytest.mark.graph

ROOT = Path(__file__).resolve().parents[4]
RUN_GRAPH = ROOT / 'scripts' / 'run_graph'
INSTALL = ROOT / 'ros2_ws' / 'install'
JOINTS = ('joint1', 'joint2', 'joint3')
TOL = 1e-9


def _installed() -> str | None:
    for pkg, exe in (('arm_sim', 'plant_node'), ('fost_controller', 'controller_node'),
                     ('fost_study', 'graph_container')):
        if not (INSTALL / pkg / 'lib' / pkg / exe).is_file():
            return f'{exe} not installed (run scripts/setup)'
    return None


needs_install = pytest.mark.skipif(_installed() is not None, reason=str(_installed()))


def offline(case: StudyCase) -> EpisodeResult:
    """Return the reference episode (classes engine, default gains and configuration)."""
    return simulate(DEFAULT_GAINS, case, engine='classes')


def compare(states: dict[int, tuple[tuple[float, ...], tuple[float, ...]]],
            case: StudyCase, ref: EpisodeResult | None = None) -> None:
    """States by step k -> (position, effort) must equal the simulator's theta and tau."""
    ref = offline(case) if ref is None else ref
    n = case.n_steps
    assert sorted(states) == list(range(n + 1)), 'steps 0..N must all be there'
    theta = np.array([states[k][0] for k in range(n)])
    tau = np.array([states[k + 1][1] for k in range(n)])
    np.testing.assert_allclose(theta, ref.theta, rtol=0, atol=TOL)
    np.testing.assert_allclose(tau, ref.tau, rtol=0, atol=TOL)
    assert np.max(np.abs(theta - ref.theta)) <= TOL


# ------------------------------------------------------------------------------ in-process
def run_in_process(opts: GraphOptions, timeout: float = 60.0) -> dict[int, Any]:
    """Run the composed, intra-process graph here; return the plant's states by step."""
    specs = plan_graph(opts, composed=True, intra_process=True)
    with tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False) as f:
        f.write(params_yaml(specs))
    args = ['--ros-args', '--params-file', f.name]
    for s in specs:
        args += s.ros_args(targeted=True)[1:]
    context = rclpy.Context()
    rclpy.init(args=args, context=context, signal_handler_options=SignalHandlerOptions.NO)
    nodes: list[Any] = []
    states: dict[int, Any] = {}
    codec = JointStateCodec(JOINTS)
    try:
        nodes = build_nodes(specs, context)
        plant = nodes[-1]

        def keep(data: bytes) -> None:
            d = codec.decode(data)
            states[round(d.stamp_ns / 1e6)] = (d.position, d.effort)

        plant.joint_states_out.connect(keep, raw=True)
        ex = make_executor('events', context=context)
        for n in nodes:
            ex.add_node(n)
        deadline = time.monotonic() + timeout
        while plant.run_state == RunStatus.RUNNING and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        assert plant.run_state == RunStatus.FINISHED, plant.counters
        ex.shutdown(timeout_sec=1.0)
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.shutdown(context=context)
        os.unlink(f.name)
    return states


@pytest.mark.parametrize(('study', 'magnitude', 'duration', 'all_stages'), [
    ('tracking', 0.0, 0.3, False),
    ('input_disturbance', -4.0, 2.05, False),
    ('output_disturbance', 0.3, 1.1, False),
    ('noise', 0.01, 0.3, True),
    ('mass', 0.12, 0.3, False),
    ('loop_delay', 1.0, 0.3, False),
    ('loop_delay', 5.0, 0.3, False),
])
def test_in_process_graph_equals_simulator(study: str, magnitude: float, duration: float,
                                           all_stages: bool) -> None:
    """The intra-process composed graph of each study equals simulate(engine='classes')."""
    opts = GraphOptions(study=study, magnitude=magnitude, duration=duration, seed=3,
                        all_stages=all_stages)
    states = run_in_process(opts)
    compare(states, StudyCase(study, magnitude, 3, duration))


@pytest.mark.parametrize(('reading', 'study', 'magnitude', 'duration'), [
    ('gl_memory_1000', 'tracking', 0.0, 1.2),
    ('gl_memory_full', 'tracking', 0.0, 0.3),
    ('alpha_integral_inside', 'tracking', 0.0, 0.3),
    ('noise_hold_0.1', 'noise', 0.01, 0.35),
    ('noise_law_uniform_01', 'noise', 0.01, 0.3),
    ('initial_state_zero', 'tracking', 0.0, 0.3),
])
def test_in_process_graph_equals_simulator_under_each_reading(reading: str, study: str,
                                                              magnitude: float,
                                                              duration: float) -> None:
    """Every reading that acts on the loop reaches the nodes: graph == its offline episode."""
    from fost_study.readings import AS_PRINTED, simulation_config
    from fost_study.reproduction.plan import ablation

    r = ablation(reading)
    opts = GraphOptions(study=study, magnitude=magnitude, duration=duration, seed=3, reading=r)
    states = run_in_process(opts)
    case = StudyCase(study, magnitude, 3, duration)
    config = simulation_config(r, study=study, duration=duration)
    ref = simulate(DEFAULT_GAINS, case, config, engine='classes')
    plain = simulate(DEFAULT_GAINS, case, simulation_config(AS_PRINTED, study=study,
                                                           duration=duration), engine='classes')
    assert np.max(np.abs(ref.theta - plain.theta)) > 1e-6  # the ablation changes the episode
    compare(states, case, ref)


# ------------------------------------------------------------------------------ processes
class Capture:
    """A /joint_states subscriber in this process, spun in a background thread."""

    def __init__(self) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('test_graph_capture', context=self.context)
        self.codec = JointStateCodec(JOINTS)
        self.states: dict[int, Any] = {}
        # a passive reader keeps everything it has acknowledged until it takes it
        qos = QoSProfile(depth=100_000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(JointState, '/joint_states', self._on_state, qos,
                                      raw=True)
        self.executor = make_executor('events', context=self.context)
        self.executor.add_node(self.node)
        self._stop = False
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _on_state(self, data: bytes) -> None:
        d = self.codec.decode(data)
        self.states[round(d.stamp_ns / 1e6)] = (d.position, d.effort)

    def _spin(self) -> None:
        while not self._stop:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        """Stop spinning and shut down."""
        self._stop = True
        self._thread.join(timeout=2.0)
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def run_graph(*args: str, timeout: float = 180.0) -> tuple[int, dict[str, Any], str]:
    """Run scripts/run_graph --json; return (exit code, summary, stderr tail)."""
    gains = () if '--params-file' in args else ('--default-gains',)  # as the oracle
    proc = subprocess.run([str(RUN_GRAPH), '--json', '--quiet', *gains, *args],
                          capture_output=True,
                          text=True, timeout=timeout, env=os.environ)
    last = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else '{}'
    return proc.returncode, json.loads(last), proc.stderr[-3000:]


@needs_install
@pytest.mark.parametrize(('study', 'magnitude', 'duration', 'extra', 'deployment'), [
    ('tracking', 0.0, 0.5, (), 'split'),
    ('tracking', 0.0, 0.5, ('--deployment', 'separate'), 'separate'),
    ('noise', 0.01, 0.5, ('--all-stages', '--deployment', 'separate'), 'separate'),
    ('input_disturbance', 5.0, 2.02, ('--all-stages', '--deployment', 'split'), 'split'),
    ('noise', 0.01, 0.5, ('--all-stages', '--deployment', 'driver'), 'driver'),
    ('noise', 0.01, 0.5, ('--all-stages', '--deployment', 'in_driver'), 'in_driver'),
    ('input_disturbance', 5.0, 2.02, ('--deployment', 'in_driver'), 'in_driver'),
    ('output_disturbance', 0.5, 1.05, ('--composed',), 'composed'),
    ('input_disturbance', 5.0, 2.02, ('--composed', '--intra-process'), 'composed'),
    ('loop_delay', 1.0, 0.5, (), 'split'),
])
def test_graph_processes_equal_simulator(study: str, magnitude: float, duration: float,
                                         extra: tuple[str, ...], deployment: str) -> None:
    """scripts/run_graph in lockstep records /joint_states equal to the simulator (1e-9)."""
    cap = Capture()
    try:
        code, summary, err = run_graph('--study', study, '--magnitude', str(magnitude),
                                       '--duration', str(duration), '--seed', '2',
                                       '--extra-subscribers', '1', *extra)
        time.sleep(0.2)
    finally:
        cap.close()
    assert code == 0, err
    assert summary['status'] == 'FINISHED' and summary['steps'] == round(duration / 1e-3)
    assert summary['deployment'] == deployment  # split is the default
    processes = {n['process'] for n in summary['nodes'].values()}
    if deployment == 'split':  # the plant's process holds the stages, the controller its own
        assert summary['nodes']['plant']['process'] == 'graph_container'
        assert summary['nodes']['fost_controller']['process'] == 'fost_controller'
        assert processes == {'graph_container', 'fost_controller'}
    if deployment == 'driver':  # the plant alone, the stages with the controller
        assert summary['nodes']['plant']['process'] == 'plant'
        assert summary['nodes']['fost_controller']['process'] == 'graph_container'
        assert processes == {'graph_container', 'plant'}
    if deployment == 'in_driver':  # the controller in the plant's process, with the stages
        assert summary['nodes']['plant']['process'] == 'graph_container'
        assert summary['nodes']['fost_controller']['process'] == 'graph_container'
        assert processes == {'graph_container'}
    compare(cap.states, StudyCase(study, magnitude, 2, duration))
    plant = summary['nodes']['plant']['counters']
    assert plant['accepted'] == summary['steps']
    # each re-publish of state 0 (a reader matched late) may be answered once more
    assert plant['rejected_stale'] <= plant['republished_state0']
    assert plant['rejected_untagged'] == 0


@needs_install
@pytest.mark.parametrize(('rate', 'study', 'magnitude', 'extra'), [
    (500, 'tracking', 0.0, ()),
    (250, 'noise', 0.01, ('--all-stages', '--deployment', 'in_driver')),
])
def test_graph_at_a_lower_rate_equals_simulator_at_that_h(rate: int, study: str,
                                                         magnitude: float,
                                                         extra: tuple[str, ...]) -> None:
    """run_graph --rate 500 / 250 in lockstep equals the simulator at h = 2 / 4 ms (1e-9)."""
    h = 1.0 / rate
    cap = Capture()
    try:
        code, summary, err = run_graph('--study', study, '--magnitude', str(magnitude),
                                       '--duration', '0.5', '--seed', '2', '--rate', str(rate),
                                       '--extra-subscribers', '1', *extra)
        time.sleep(0.2)
    finally:
        cap.close()
    assert code == 0, err
    assert summary['rate_hz'] == rate and summary['steps'] == round(0.5 / h)
    by_step = {round(ms * 1e-3 / h): v for ms, v in cap.states.items()}  # keyed by ms
    from fost_study.readings import DEFAULT, simulation_config

    # the simulator at that h: its controller's h, one noise draw per step (run_graph's reading)
    case = StudyCase(study, magnitude, 2, 0.5, h)
    cfg = simulation_config(dataclasses.replace(DEFAULT, noise_hold=h), study=study,
                            duration=0.5, h=h)
    compare(by_step, case, simulate(DEFAULT_GAINS, case, cfg, engine='classes'))
    # and not the 1 kHz episode: the rate reaches the controller's operators and the plant
    ref_1k = offline(StudyCase(study, magnitude, 2, 0.5))
    theta = np.array([by_step[k][0] for k in range(round(0.5 / h))])
    assert np.max(np.abs(theta - ref_1k.theta[::round(h / 1e-3)])) > 1e-6


@needs_install
@pytest.mark.flaky(reruns=2)  # wall-clock 1 kHz loop on a shared 2-core machine: timing, not logic
@pytest.mark.parametrize('extra', [(), ('--busy-poll',)], ids=['sleeping', 'busy_poll'])
def test_realtime_mode_two_seconds(record_property: Any, extra: tuple[str, ...]) -> None:
    """A 2 s realtime run (the controller sleeping or polling) finishes its 2000 cycles.

    With two CPUs or more the two processes are pinned, one each (run_graph's realtime
    default), and it reports its timing figures.
    """
    code, summary, err = run_graph('--study', 'tracking', '--mode', 'realtime',
                                   '--duration', '2', *extra)
    assert code == 0, err
    if len(os.sched_getaffinity(0)) >= 2:
        assert sorted(map(tuple, summary['pinned_cpus'].values())) == [
            (c,) for c in sorted(os.sched_getaffinity(0))[:2]]
    c = summary['nodes']['plant']['counters']
    assert summary['status'] == 'FINISHED' and c['cycles'] == 2000
    rate = c['cycles'] / (c['wall_us'] / 1e6)
    figures = {'rate_hz': round(rate, 1), 'late_pct': 100.0 * c['late_cycles'] / c['cycles'],
               'overruns': c['overruns'], 'jitter_us_p99': c['jitter_us_p99'],
               'latency_us_p50': c['latency_us_p50'], 'latency_us_p99': c['latency_us_p99'],
               'stale_commands': c['stale_commands']}
    for k, v in figures.items():
        record_property(k, v)
    print('realtime 2 s:', figures, file=sys.stderr)
    assert 100.0 < rate < 1010.0, figures  # paced by the wall clock (targets: bench_graph)


@needs_install
def test_run_graph_fails_when_a_node_fails(tmp_path: Path) -> None:
    """A controller that cannot start (gain out of range) makes run_graph exit non-zero."""
    bad = tmp_path / 'bad.yaml'  # a complete gains file (run_graph checks that) the node refuses
    shipped = INSTALL / 'fost_controller' / 'share' / 'fost_controller' / 'config'
    text = (shipped / 'fostfpid.yaml').read_text()
    kp = next(line for line in text.splitlines() if line.strip().startswith('kp:'))
    bad.write_text(text.replace(kp, kp.split(':')[0] + ': -5.0', 1))
    code, summary, err = run_graph('--study', 'tracking', '--duration', '0.2',
                                   '--params-file', str(bad), '--startup-timeout', '60')
    assert code == 1, err
    assert not summary['ok'] and 'fost_controller' in summary['failure']


@needs_install
@pytest.mark.parametrize(('deployment', 'processes'), [('split', 2), ('separate', 3)])
def test_run_graph_sigint_stops_every_child(deployment: str, processes: int) -> None:
    """SIGINT during a run stops all children (no orphans) and exits 130."""
    proc = subprocess.Popen([str(RUN_GRAPH), '--json', '--quiet', '--study', 'tracking',
                             '--duration', '0', '--deployment', deployment],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=os.environ)
    try:
        deadline = time.monotonic() + 90
        kids: list[int] = []
        while time.monotonic() < deadline and len(kids) < processes:
            time.sleep(0.5)
            out = subprocess.run(['pgrep', '-P', str(proc.pid)], capture_output=True,
                                 text=True).stdout
            kids = [int(p) for p in out.split()]
        assert len(kids) == processes, kids
        time.sleep(2.0)
        proc.send_signal(signal.SIGINT)
        stdout, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    summary = json.loads(stdout.strip().splitlines()[-1])
    assert summary['interrupted'] and summary['steps'] >= 0
    for pid in kids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
