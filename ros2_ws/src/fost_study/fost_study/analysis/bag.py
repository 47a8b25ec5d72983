"""Read a recorded run (rosbag2, MCAP or SQLite3) into per-step arrays.

The bag is read with ``rosbags.highlevel.AnyReader``, whose typestore is built from the
message definitions stored in the bag itself (the recorder writes them for every connection,
``fost_msgs`` included), so no ROS installation is needed.

Alignment (``docs/design.md``): step ``k`` is the stamp ``t_k`` carried by
``/joint_states`` (``theta_k``, effort ``tau_{k-1}``) and ``/reference`` (``r_k``); the
measurement ``y_k`` is ``/joint_states/measured`` with that stamp (else
``/joint_states/disturbed``, else ``theta_k``: the graph of a study without an output
disturbance or noise stage feeds ``/joint_states`` to the controller); the command ``u_k`` is the
``/fost_controller/commands`` message tagged ``joints@<sec>.<nanosec>`` = ``t_k``; the
controller internals are ``/fost_controller/state`` with stamp ``t_k``. The applied torque is
``tau_k = effort`` of the joint state at ``t_{k+1}``; for the last step, when the plant did not
publish the state after it, ``tau_{N-1} = clip(c_{N-1}, +-effort_limit)`` from
``/fost_controller/commands/disturbed`` (else ``u_{N-1}``) — noted in :attr:`RunData.notes`.
``N`` is the plant's ``/plant/status.steps`` when the run FINISHED, else the number of
complete steps found.

A bag killed with SIGKILL has no ``metadata.yaml`` (and its MCAP file no summary section):
:class:`BagError` says so rather than guessing at its content, and points to
``scripts/analyze --salvage`` (:mod:`fost_study.salvage`), which copies what the recorder had
flushed into a complete bag.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from .run import RunData

__all__ = ['BagError', 'TOPICS', 'read_bag', 'read_run_config', 'resolve_bag']

#: Topics read, by role.
TOPICS = {
    'state': '/joint_states',
    'reference': '/reference',
    'disturbed': '/joint_states/disturbed',
    'measured': '/joint_states/measured',
    'command': '/fost_controller/commands',
    'command_disturbed': '/fost_controller/commands/disturbed',
    'controller_state': '/fost_controller/state',
    'status': '/plant/status',
}

_TAG = re.compile(r'^joints@(\d+)\.(\d{9})$')
_STATUS = {0: 'RUNNING', 1: 'FINISHED', 2: 'FAILED'}
_NS = 1_000_000_000
#: JointControllerState field -> RunData internal name.
_JCS_FIELDS = {'error': 'e', 'error_derivative': 'de', 'fuzzy_e': 'E', 'fuzzy_de': 'DE',
               'layer1_output': 'U', 'alpha': 'alpha', 'integral': 'integral'}


class BagError(ValueError):
    """A path is not a readable, complete recording of a run; the message says which and why."""


def resolve_bag(path: str | Path) -> Path:
    """Return the bag directory for ``path`` (a bag dir or a storage file inside one).

    Raises
    ------
    BagError
        Missing path, a directory without ``metadata.yaml`` (truncated or not a bag), a file
        that is not a bag's storage file.

    """
    p = Path(path).expanduser()
    if not p.exists():
        raise BagError(f'{p}: no such file or directory')
    if p.is_file():
        if p.suffix in ('.mcap', '.db3') and (p.parent / 'metadata.yaml').is_file():
            return p.parent
        if p.name == 'metadata.yaml':
            return p.parent
        raise BagError(f'{p}: not a rosbag2 bag (expected a bag directory with metadata.yaml)')
    if not (p / 'metadata.yaml').is_file():
        storage = sorted(p.glob('*.mcap')) + sorted(p.glob('*.db3'))
        if storage:
            sizes = ', '.join(f'{s.name} {s.stat().st_size} B' for s in storage)
            raise BagError(
                f'{p}: truncated bag: no metadata.yaml beside {sizes} (the recorder did not '
                'close it: killed, or still running?). Recover what it flushed with '
                f'scripts/analyze --salvage {p} --out FIXED.'
            )
        raise BagError(f'{p}: not a rosbag2 bag (no metadata.yaml, no .mcap/.db3 file)')
    return p


def read_run_config(bag: Path) -> dict[str, Any]:
    """Return the run configuration of a bag (``run_config.json``, else ``custom_data``)."""
    f = bag / 'run_config.json'
    if f.is_file():
        try:
            data = json.loads(f.read_text(encoding='utf8'))
            if isinstance(data, dict):
                return data
        except json.JSONDecodeError:
            pass
    try:
        import yaml

        meta = yaml.safe_load((bag / 'metadata.yaml').read_text(encoding='utf8'))
        custom = (meta or {}).get('rosbag2_bagfile_information', {}).get('custom_data') or {}
        if 'run_config' in custom:
            data = json.loads(custom['run_config'])
            if isinstance(data, dict):
                return data
    except Exception:  # noqa: BLE001 - metadata problems surface when the bag is opened
        pass
    return {}


def _stamp(msg: Any) -> int:
    return int(msg.header.stamp.sec) * _NS + int(msg.header.stamp.nanosec)


def _tag(msg: Any) -> int | None:
    dims = msg.layout.dim
    if not len(dims):
        return None
    m = _TAG.match(dims[0].label)
    return None if m is None else int(m.group(1)) * _NS + int(m.group(2))


def _ordered(names: list[str], values: Any, joints: list[str]) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64)
    if names == joints or not names:
        return arr
    index = {n: i for i, n in enumerate(names)}
    return arr[[index[j] for j in joints]]


def _same(a: Any, b: Any) -> bool:
    """Whether two decoded payloads of one stamp are equal (a re-published message)."""
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and np.array_equal(a, b)
    if isinstance(a, tuple) and isinstance(b, tuple) and len(a) == len(b):
        return all(_same(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


def _read_messages(bag: Path) -> tuple[dict[str, dict[int, Any]], dict[str, Any]]:
    """Decode the topics of :data:`TOPICS` into ``role -> {stamp_ns: payload}``."""
    from rosbags.highlevel import AnyReader

    by_topic = {v: k for k, v in TOPICS.items()}
    data: dict[str, dict[int, Any]] = {role: {} for role in TOPICS}
    extra: dict[str, Any] = {'status': None, 'controller_type': None, 'untagged': 0,
                             'duplicates': 0, 'joint_names': None}
    try:
        reader = AnyReader([bag])
        reader.open()
    except Exception as exc:  # noqa: BLE001 - any failure to open is reported as such
        raise BagError(f'{bag}: cannot open bag: {type(exc).__name__}: {exc}') from None
    try:
        conns = [c for c in reader.connections if c.topic in by_topic]
        for conn, _t, raw in reader.messages(connections=conns):
            role = by_topic[conn.topic]
            msg = reader.deserialize(raw, conn.msgtype)
            if role == 'status':
                extra['status'] = (int(msg.state), int(msg.steps), float(msg.sim_time),
                                   str(msg.detail))
                continue
            if role in ('command', 'command_disturbed'):
                key = _tag(msg)
                if key is None:
                    extra['untagged'] += 1
                    continue
                payload: Any = np.asarray(msg.data, dtype=np.float64)
            elif role == 'controller_state':
                key = _stamp(msg)
                extra['controller_type'] = msg.controller_type or extra['controller_type']
                payload = ([j.name for j in msg.joints],
                           {f: [float(getattr(j, f)) for j in msg.joints] for f in _JCS_FIELDS})
            else:
                key = _stamp(msg)
                names = list(msg.name)
                if role == 'state' and extra['joint_names'] is None:
                    extra['joint_names'] = names
                payload = (names, np.asarray(msg.position, dtype=np.float64),
                           np.asarray(msg.effort, dtype=np.float64))
            if key in data[role] and not _same(data[role][key], payload):
                extra['duplicates'] += 1
            data[role][key] = payload
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - a corrupt chunk, an undecodable message, ...
        raise BagError(f'{bag}: cannot read messages: {type(exc).__name__}: {exc}') from None
    finally:
        reader.close()
    return data, extra


def _case_id(study: Any, magnitude: float | None, seed: Any, config: dict[str, Any]) -> str | None:
    """``StudyCase(...).case_id`` of the run configuration, or None if it names no valid case."""
    if not isinstance(study, str) or magnitude is None:
        return None
    try:
        from fost_study.simulator import StudyCase

        kw = {k: config[k] for k in ('duration', 'h') if isinstance(config.get(k), (int, float))}
        return StudyCase(study, magnitude, int(seed or 0), **kw).case_id
    except Exception:  # noqa: BLE001 - an unknown study or odd values: no id
        return None


def read_bag(path: str | Path) -> RunData:
    """Read a recorded run into :class:`RunData` (see the module docstring for the alignment).

    Raises
    ------
    BagError
        The path is not a complete bag, or it lacks the topics a run needs.

    """
    bag = resolve_bag(path)
    config = read_run_config(bag)
    data, extra = _read_messages(bag)
    notes: list[str] = []
    if not data['state']:
        raise BagError(f'{bag}: no {TOPICS["state"]} messages: not a recording of the arm graph')
    if not data['reference']:
        raise BagError(f'{bag}: no {TOPICS["reference"]} messages (reference node not recorded)')
    joints = list(extra['joint_names'] or [])
    stamps = sorted(set(data['state']) & set(data['reference']))
    if not stamps:
        raise BagError(f'{bag}: /joint_states and /reference share no stamp')
    status = extra['status']
    status_name = _STATUS.get(status[0], 'unknown') if status else 'unknown'
    n_expected = status[1] if status and status_name == 'FINISHED' else None
    # steps answered by the controller (the last joint state may be the final, unanswered one)
    commanded = [s for s in stamps if s in data['command']]
    if not commanded:
        raise BagError(f'{bag}: no {TOPICS["command"]} message answers a joint state '
                       f'({extra["untagged"]} untagged commands)')
    steps = stamps[:n_expected] if n_expected is not None else commanded
    if n_expected is not None and len(stamps) < n_expected:
        raise BagError(f'{bag}: plant reports {n_expected} steps but only {len(stamps)} have '
                       'both /joint_states and /reference (messages lost)')
    t_ns = np.asarray(steps, dtype=np.int64)
    h = config.get('h')
    if not isinstance(h, (int, float)) or not h > 0:
        h = float(np.median(np.diff(t_ns))) / _NS if len(t_ns) > 1 else 1e-3
    h = float(h)
    expected = np.round((np.arange(len(t_ns)) * h + t_ns[0] / _NS) * _NS).astype(np.int64)
    gaps = np.flatnonzero(np.abs(t_ns - expected) > 1000)
    if gaps.size:
        k = int(gaps[0])
        raise BagError(f'{bag}: steps are not evenly spaced at h = {h:g} s: step {k} has stamp '
                       f'{t_ns[k] / _NS:.9f} s, expected {expected[k] / _NS:.9f} s '
                       '(messages lost)')
    missing_u = [s for s in steps if s not in data['command']]
    if missing_u:
        raise BagError(f'{bag}: {len(missing_u)} of {len(steps)} steps have no tagged command '
                       f'(first at t = {missing_u[0] / _NS:.9f} s)')

    def rows(role: str, idx: int = 1) -> np.ndarray:
        return np.stack([_ordered(data[role][s][0], data[role][s][idx], joints) for s in steps])

    theta = rows('state')
    r = rows('reference')
    if all(s in data['measured'] for s in steps):
        y = rows('measured')
    elif all(s in data['disturbed'] for s in steps):
        y = rows('disturbed')
        notes.append('no /joint_states/measured: y = /joint_states/disturbed')
    else:
        y = theta.copy()  # the graph of this study has no output-disturbance or noise stage
        if config.get('study') in ('output_disturbance', 'noise'):
            notes.append('no measured/disturbed joint states: y = theta')
    u = np.stack([data['command'][s] for s in steps])
    limit = float(config.get('effort_limit', 200.0))
    tau = np.empty_like(u)
    fallback: list[tuple[int, str]] = []
    all_js = sorted(data['state'])
    nxt = {a: b for a, b in zip(all_js[:-1], all_js[1:], strict=True)}
    for k, s in enumerate(steps):
        after = nxt.get(s)
        eff = data['state'][after][2] if after is not None else np.empty(0)
        if after is not None and eff.size == len(joints):
            tau[k] = _ordered(data['state'][after][0], eff, joints)
        else:
            c = data['command_disturbed'].get(s)
            src = 'commands/disturbed' if c is not None else 'commands'
            c = c if c is not None else data['command'][s]
            tau[k] = np.clip(c, -limit, limit)
            fallback.append((k, src))
    if fallback:
        k0, src0 = fallback[0]
        notes.append(f'tau = clip({src0}, +-{limit:g}) at {len(fallback)} step(s) from k = {k0} '
                     '(no later joint state with effort)')
    internals: dict[str, np.ndarray] = {}
    cs = data['controller_state']
    if all(s in cs for s in steps):
        for field_name, key in _JCS_FIELDS.items():
            internals[key] = np.stack([
                _ordered(cs[s][0], cs[s][1][field_name], joints) for s in steps])
    elif data['controller_state']:
        notes.append('controller state missing for some steps: internals not extracted')
    if extra['duplicates']:
        notes.append(f'{extra["duplicates"]} stamps carried differing messages (last kept)')
    if status_name != 'FINISHED':
        notes.append(f'plant status {status_name}'
                     + (f': {status[3]}' if status and status[3] else ''))
    controller = str(config.get('controller') or config.get('controller_type')
                     or extra['controller_type'] or 'unknown').lower()
    study = config.get('study')
    magnitude = config.get('magnitude', config.get('case'))
    try:
        magnitude = None if magnitude is None else float(magnitude)
    except (TypeError, ValueError):
        magnitude = None
    arm = dict(config.get('arm') or {})
    if not arm and study == 'mass' and magnitude is not None:
        arm = {'m3': magnitude}
    seed = config.get('seed')
    case_id = config.get('case_id') or _case_id(study, magnitude, seed, config)
    return RunData(
        t=t_ns / _NS, r=r, theta=theta, y=y, u=u, tau=tau, h=h, controller=controller,
        internals=internals, joint_names=tuple(joints), study=study, magnitude=magnitude,
        case_id=case_id, seed=None if seed is None else int(seed), arm=arm,
        source=str(bag), config=config, status=status_name, notes=notes)
