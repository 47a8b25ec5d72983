"""Micro-benchmark of the command and joint-state tags: microseconds per message, before/after.

``python ros2_ws/src/fost_ros/test/bench_auth.py`` (with ``scripts/env.sh`` sourced) prints the
best of 7 repeats of encoding and decoding a 3-joint command and joint state with
:mod:`fost_ros.cdr` alone and with a tag added / verified (:mod:`fost_ros.command_auth`).
"""

from __future__ import annotations

import hmac
import timeit

from fost_ros.cdr import JointStateCodec, decode_command, encode_command_cdr
from fost_ros.command_auth import Signer, Verifier, new_run_key, parse_run_key, writer_key


def best_us(stmt: str, env: dict, number: int = 5000) -> float:
    """Return the best of 7 timings of ``stmt`` in microseconds per call."""
    return min(timeit.repeat(stmt, number=number, repeat=7, globals=env)) / number * 1e6


def main() -> None:
    """Print the table of timings."""
    run_key = parse_run_key(new_run_key())
    assert run_key is not None
    key = writer_key(run_key, 'fost_controller')
    env = {
        'enc': encode_command_cdr, 'dec': decode_command, 'sign': Signer(key),
        'ver': Verifier({'/fost_controller': key}), 'vals': [1.5, -2.0, 3.25],
        'tag': 1_234_000_000, 'codec': JointStateCodec(['joint1', 'joint2', 'joint3']),
        'p': [0.1, 0.2, 0.3], 'v': [0.0, 0.1, 0.2], 'e': [1.0, 2.0, 3.0],
    }
    env['cmd'] = encode_command_cdr(env['vals'], env['tag'])
    env['scmd'] = env['sign'].command(env['cmd'])
    env['js'] = env['codec'].encode(5_000_000, env['p'], env['v'], env['e'])
    env['sjs'] = env['sign'].joint_state(env['js'])
    rows = [
        ('command encode', 'enc(vals, tag)', 'sign.command(enc(vals, tag))'),
        ('command decode', 'dec(cmd)', 'dec(ver.command(scmd)[0])'),
        ('joint state encode', 'codec.encode(5_000_000, p, v, e)',
         'sign.joint_state(codec.encode(5_000_000, p, v, e))'),
        ('joint state decode', 'codec.decode(js)', 'codec.decode(ver.joint_state(sjs)[0])'),
    ]
    print(f"{'us per message':20s} {'untagged':>9s} {'tagged':>9s} {'added':>7s}")
    for name, before, after in rows:
        b, a = best_us(before, env), best_us(after, env)
        print(f'{name:20s} {b:9.2f} {a:9.2f} {a - b:7.2f}')
    env['hmac'] = hmac
    alone = best_us("hmac.digest(sign.key, cmd, 'sha256')", env)
    print(f"{'hmac.digest alone':20s} {alone:9.2f}")


if __name__ == '__main__':
    main()
