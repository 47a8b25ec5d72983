"""The HMAC tags of fost_ros.command_auth: standard messages, one writer each, tamper evident.

The expected tags are recomputed here with :func:`hmac.new` over the untagged CDR that
:mod:`fost_ros.cdr` produces, and the tagged bytes are parsed by rclpy's own deserializer, so the
tests do not lean on the module's own parsing.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import stat
from pathlib import Path

import pytest

rclpy = pytest.importorskip('rclpy')
from fost_ros.cdr import JointStateCodec, decode_command, encode_command_cdr  # noqa: E402
from fost_ros.command_auth import (  # noqa: E402
    SIG_PREFIX,
    AuthError,
    Signer,
    Verifier,
    new_run_key,
    parse_run_key,
    writer_key,
)
from fost_ros.input_guard import read_key_file, write_private  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

RUN_KEY = bytes(range(32))
CTRL = writer_key(RUN_KEY, 'fost_controller')
JOINTS = ['joint1', 'joint2', 'joint3']
VALUES = [50.0, -50.0, 20.0]
TAG = 1_234_000_000


def _expected_label(key: bytes, plain: bytes) -> str:
    return 'hmac128:' + hmac.new(key, plain, hashlib.sha256).hexdigest()[:32]


def test_writer_key_is_hmac_of_the_node_name() -> None:
    """A writer's key is HMAC-SHA256(run key, 'fost-writer:<name>'), the same with a slash."""
    want = hmac.new(RUN_KEY, b'fost-writer:plant', hashlib.sha256).digest()
    assert writer_key(RUN_KEY, 'plant') == want
    assert writer_key(RUN_KEY, '/plant') == want
    assert writer_key(RUN_KEY, 'reference') != want


@pytest.mark.parametrize('tag', [TAG, None])
def test_tagged_command_is_a_standard_message(tag: int | None) -> None:
    """Rclpy reads a tagged command: same values, lockstep tag kept, the HMAC as the last dim."""
    plain = encode_command_cdr(VALUES, tag)
    msg = deserialize_message(Signer(CTRL).command(plain), Float64MultiArray)
    assert list(msg.data) == VALUES
    labels = [d.label for d in msg.layout.dim]
    assert labels[-1] == _expected_label(CTRL, plain)
    if tag is None:
        assert len(labels) == 1
        assert (msg.layout.dim[0].size, msg.layout.dim[0].stride) == (3, 3)
    else:
        assert labels[0] == 'joints@1.234000000'
        assert [(d.size, d.stride) for d in msg.layout.dim] == [(3, 3), (1, 1)]


def test_tagged_joint_state_is_a_standard_message() -> None:
    """Rclpy reads a tagged joint state: fields unchanged, the HMAC as its frame id."""
    codec = JointStateCodec(JOINTS)
    plain = codec.encode(7_000_000, [0.1, 0.2, 0.3], [1.0, 2.0, 3.0], [4.0, 5.0, 6.0])
    msg = deserialize_message(Signer(CTRL).joint_state(plain), JointState)
    assert msg.header.frame_id == _expected_label(CTRL, plain)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (0, 7_000_000)
    assert list(msg.name) == JOINTS
    assert list(msg.position) == [0.1, 0.2, 0.3]
    assert list(msg.effort) == [4.0, 5.0, 6.0]


def test_verify_returns_the_untagged_bytes_and_the_writer() -> None:
    """Verification gives back the exact untagged CDR (fast decode path) and names the writer."""
    verifier = Verifier({'/plant': writer_key(RUN_KEY, 'plant'), '/fost_controller': CTRL})
    plain = encode_command_cdr(VALUES, TAG)
    got, writer = verifier.command(Signer(CTRL).command(plain))
    assert (got, writer) == (plain, '/fost_controller')
    assert decode_command(got) == (tuple(VALUES), TAG)
    codec = JointStateCodec(JOINTS)
    js = codec.encode(3_000_000, [1.0, 2.0, 3.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    got, writer = verifier.joint_state(Signer(writer_key(RUN_KEY, 'plant')).joint_state(js))
    assert (got, writer) == (js, '/plant')


def test_each_of_several_writers_is_named() -> None:
    """A consumer of two writers attributes each tag to the right one, in any order."""
    keys = {'/plant': writer_key(RUN_KEY, 'plant'), '/reference': writer_key(RUN_KEY, 'reference')}
    verifier = Verifier(keys)
    plain = encode_command_cdr(VALUES, TAG)
    for name in ('/reference', '/plant', '/plant', '/reference'):
        assert verifier.command(Signer(keys[name]).command(plain)) == (plain, name)


def test_missing_forged_and_foreign_tags_are_rejected() -> None:
    """No tag, a random tag, another writer's tag: all rejected_unauthenticated."""
    verifier = Verifier({'/fost_controller': CTRL})
    plain = encode_command_cdr(VALUES, TAG)
    forged = bytearray(Signer(CTRL).command(plain))
    at = bytes(forged).index(SIG_PREFIX) + len(SIG_PREFIX)
    forged[at:at + 32] = os.urandom(16).hex().encode()
    foreign = Signer(writer_key(RUN_KEY, 'rogue')).command(plain)
    for data in (plain, bytes(forged), foreign):
        with pytest.raises(AuthError) as info:
            verifier.command(data)
        assert info.value.key == 'rejected_unauthenticated'


def test_any_changed_value_or_stamp_breaks_the_tag() -> None:
    """Flipping one bit of the values or of the lockstep tag makes the command unverifiable."""
    verifier = Verifier({'/fost_controller': CTRL})
    signed = Signer(CTRL).command(encode_command_cdr(VALUES, TAG))
    label_at = signed.index(b'joints@1.') + len('joints@1.')
    for pos in (len(signed) - 1, len(signed) - 9, label_at):
        tampered = bytearray(signed)
        tampered[pos] ^= 0x01
        with pytest.raises(AuthError):
            verifier.command(bytes(tampered))


def test_truncated_command_is_an_encoding_error() -> None:
    """A command cut inside its layout is rejected_encoding, not an exception of another kind."""
    signed = Signer(CTRL).command(encode_command_cdr(VALUES, TAG))
    with pytest.raises(AuthError) as info:
        Verifier({'/fost_controller': CTRL}).command(signed[:20])
    assert info.value.key == 'rejected_encoding'


def test_joint_state_with_a_frame_id_cannot_be_tagged() -> None:
    """Only the graph's frame-less joint states take a tag (it replaces the empty frame id)."""
    codec = JointStateCodec(JOINTS, frame_id='base')
    with pytest.raises(ValueError, match='empty frame_id'):
        Signer(CTRL).joint_state(codec.encode(0, [0.0] * 3, [0.0] * 3, [0.0] * 3))


def test_without_a_key_messages_pass_unchanged() -> None:
    """Signer(None) is the identity: a graph without a run key publishes what it did before."""
    plain = encode_command_cdr(VALUES, TAG)
    assert Signer(None).command(plain) is plain
    assert not Signer(None).enabled


def test_run_keys_are_random_and_validated() -> None:
    """new_run_key gives 64 fresh hex digits; short or non-hex keys are refused with a reason."""
    a, b = new_run_key(), new_run_key()
    assert a != b and len(a) == 64 and parse_run_key(a) == bytes.fromhex(a)
    assert parse_run_key('') is None
    for bad in ('abcd', 'zz' * 32):
        with pytest.raises(ValueError, match='at least 32 hex digits'):
            parse_run_key(bad)


def test_key_file_must_be_private(tmp_path: Path) -> None:
    """write_private makes a 0600 file; a group-readable key file is refused."""
    path = tmp_path / 'run.key'
    write_private(path, new_run_key())
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert read_key_file(str(path)) == bytes.fromhex(path.read_text())
    path.chmod(0o640)
    with pytest.raises(ValueError, match='0600'):
        read_key_file(str(path))
    with pytest.raises(ValueError, match='cannot be read'):
        read_key_file(str(tmp_path / 'missing.key'))
