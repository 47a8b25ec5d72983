"""What ``controller_node`` logs when it starts: the controller, its reference, its gains."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from fost_controller.controller_params import GAIN_PARAMETERS

__all__ = ['gains_message', 'gains_text', 'params_files', 'reference_description']


def params_files(argv: list[str]) -> list[str]:
    """Return the ``--params-file`` arguments of a command line (after ``--ros-args``)."""
    if '--ros-args' not in argv:
        return []
    rest = argv[argv.index('--ros-args') + 1:]
    return [rest[i + 1] for i, a in enumerate(rest[:-1]) if a == '--params-file']


def reference_description(mode: str, reference_topic: str, trajectory_topic: str) -> str:
    """Return where the reference of ``reference_mode`` ``mode`` comes from, for the log."""
    sources = {'paired': f"'{reference_topic}' paired by stamp",
               'latest': f"'{reference_topic}' (latest value)",
               'trajectory': f"'{trajectory_topic}' (JointTrajectory)",
               'auto': f"'{reference_topic}' (latest value) or '{trajectory_topic}' "
                       '(JointTrajectory), the newest'}
    return sources[mode]


def gains_text(joints: Sequence[str], gain_values: Sequence[Mapping[str, float]]) -> str:
    """Return the gains in force, ``joint1: kp=... kd=...; ...`` (ROS names)."""
    inverse = {f: s for s, f in GAIN_PARAMETERS.items()}
    return '; '.join(
        f'{j}: ' + ' '.join(f'{inverse.get(f, f)}={v:.10g}' for f, v in g.items())
        for j, g in zip(joints, gain_values, strict=True))


def gains_message(argv: list[str], joints: Sequence[str],
                  gain_values: Sequence[Mapping[str, float]]) -> str:
    """Return the start log's line of the gains and the params files they came from."""
    files = params_files(argv)
    return (f"gains ({'params files ' + ', '.join(files) if files else 'no params file'} on "
            f'the command line; a gain no file sets is the default): '
            f'{gains_text(joints, gain_values)}')
