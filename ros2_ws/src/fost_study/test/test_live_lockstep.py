"""Live tuning through the lockstep graph: real processes, the same record twice.

``plant_node`` (lockstep, unbounded, ``/clock`` every step, ``recorder_window`` W) and
``controller_node`` (the protocol's FOSTFPID delay set, lockstep tags, ``reference_mode
trajectory``, ``use_sim_time``) as separate processes, the tuner in this process through
:class:`fost_study.live_tuning.ros_arm.RosArm` with its gate on the plant's progress topic:
every gain change and trajectory lands at a defined cycle of the plant, so two runs of the
same tuning (a start episode and two candidates of 0.3 s, with returns) write equal records
(all but the wall times). A private ROS_DOMAIN_ID keeps the processes to themselves.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('trajectory_msgs')

pytestmark = pytest.mark.graph

ROOT = Path(__file__).resolve().parents[4]
INSTALL = ROOT / 'ros2_ws' / 'install'
PLANT = INSTALL / 'arm_sim' / 'lib' / 'arm_sim' / 'plant_node'
CONTROLLER = INSTALL / 'fost_controller' / 'lib' / 'fost_controller' / 'controller_node'
# the protocol's FOSTFPID delay set (the refined one shipped in config/ crosses the 0.1 rad
# bound in this test's 0.3 s episodes and 1 s moves)
GAINS = ROOT / 'docs' / 'reproduction' / 'tuning_delay' / 'refine' / 'start' / 'fostfpid.yaml'
WINDOW = 20

needs_install = pytest.mark.skipif(not (PLANT.is_file() and CONTROLLER.is_file()),
                                   reason='run scripts/setup')


def _stop(proc: subprocess.Popen) -> None:
    """SIGINT, then SIGKILL after 5 s."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5.0)


def _one_run(tmp: Path, name: str, domain: int) -> dict[str, Any]:
    """Start the graph, tune 3 candidates through the gate, stop the graph; the record."""
    from fost_controller.params_file import read_params_file
    from fost_study.live_tuning.config import EpisodeConfig, Limits, SearchConfig
    from fost_study.live_tuning.ros_arm import RosArm
    from fost_study.live_tuning.runner import run_live
    from fost_study.tuning.space import FIELDS, build_space

    os.environ['ROS_DOMAIN_ID'] = str(domain)
    env = {**os.environ}
    logs = {n: (tmp / f'{name}_{n}.log').open('w') for n in ('plant', 'controller')}
    arm = None
    procs: list[subprocess.Popen] = []
    try:
        procs.append(subprocess.Popen(
            [str(CONTROLLER), '--ros-args', '--params-file', str(GAINS), '-p',
             'use_sim_time:=true', '-p', 'lockstep:=true', '-p', 'reference_mode:=trajectory',
             '-p', 'reference_time:=stamp', '-p', 'state_timeout:=30.0'],  # the gate holds
            # the loop while the tuner acts
            env=env, stdout=logs['controller'], stderr=subprocess.STDOUT))
        deadline = time.monotonic() + 60.0
        while True:  # the controller's parameter services first, then the tuner, the plant
            try:
                arm = RosArm('/fost_controller', timeout=30.0, gate='/recorder/progress')
                break
            except Exception:  # noqa: BLE001 - not up yet
                if time.monotonic() > deadline:
                    raise
        procs.append(subprocess.Popen(
            [str(PLANT), '--ros-args', '-p', 'mode:=lockstep', '-p', 'duration:=0.0', '-p',
             'commands_topic:=/fost_controller/commands', '-p',
             f'recorder_window:={WINDOW}', '-p', 'clock_period:=0.001', '-p',
             'lockstep_timeout:=30.0'],
            env=env, stdout=logs['plant'], stderr=subprocess.STDOUT))
        p = read_params_file(GAINS)
        x = [float(g[f]) for g in p.gains for f in FIELDS]
        episode = EpisodeConfig(duration=0.3, lead=0.02, tail=0.1, settle=0.2)
        return run_live(arm, build_space('fostfpid'), x, episode, Limits(),
                        SearchConfig(search='cma', episodes=2, seed=5, popsize=4),
                        tmp / f'{name}.json', log=print)
    finally:
        for proc in reversed(procs):
            _stop(proc)
        if arm is not None:
            arm.close()
        for f in logs.values():
            f.close()


@needs_install
@pytest.mark.slow  # two real processes started twice, 3 episodes each: ~30-90 s of wall time
@pytest.mark.flaky(reruns=1)  # two process pairs on a shared 2-core machine
def test_the_same_tuning_through_the_lockstep_graph_gives_the_same_record(
        tmp_path: Path) -> None:
    """Two gated runs of one tuning on the lockstep graph write equal records (but wall times)."""
    domain = random.randint(60, 99)
    first = _one_run(tmp_path, 'a', domain)
    second = _one_run(tmp_path, 'b', domain)
    assert len(first['episodes']) == 3
    assert all(e['obf'] is not None for e in first['episodes'])
    for key in ('setup', 'episodes', 'best'):
        assert first[key] == second[key], key
