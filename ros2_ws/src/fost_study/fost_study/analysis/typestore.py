"""Typestores for writing and reading the project's bags (rosbags, no rclpy).

Bags are self-describing: every connection stores its message definition (``ros2msg``) and
RIHS01 hash, so a reader needs nothing but the bag. To *write* them, the recorder needs a
typestore that knows every recorded type: the Jazzy standard types that rosbags ships
(:data:`rosbags.typesys.Stores.ROS2_JAZZY`) plus ``fost_msgs``, parsed from its ``.msg``
files. Those are looked up in the installed share directory
(``ament_index_python.get_package_share_directory('fost_msgs')/msg``) and, when the package is
not installed, in the source tree (``ros2_ws/src/fost_msgs/msg``).
"""

from __future__ import annotations

from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

__all__ = ['fost_msgs_dir', 'message_types_from_dir', 'project_typestore']

#: ``ros2_ws/src/fost_msgs/msg`` relative to this file (the source-tree fallback).
_SOURCE_MSG_DIR = Path(__file__).resolve().parents[3] / 'fost_msgs' / 'msg'


def fost_msgs_dir() -> Path:
    """Directory holding the ``fost_msgs`` ``.msg`` files (installed share dir, else source).

    Raises
    ------
    FileNotFoundError
        Neither the installed share directory nor the source tree has them.

    """
    candidates: list[Path] = []
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )

        try:
            candidates.append(Path(get_package_share_directory('fost_msgs')) / 'msg')
        except PackageNotFoundError:
            pass
    except ImportError:  # pragma: no cover - ament_index_python ships with every ROS install
        pass
    candidates.append(_SOURCE_MSG_DIR)
    for cand in candidates:
        if cand.is_dir() and any(cand.glob('*.msg')):
            return cand
    raise FileNotFoundError(
        'fost_msgs .msg files not found in ' + ', '.join(str(c) for c in candidates)
        + ' (run scripts/setup)'
    )


def message_types_from_dir(msg_dir: Path, package: str) -> dict[str, object]:
    """Parse every ``<Name>.msg`` of ``msg_dir`` as ``<package>/msg/<Name>`` (a typesdict)."""
    types: dict[str, object] = {}
    for path in sorted(msg_dir.glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(encoding='utf8'),
                                        f'{package}/msg/{path.stem}'))
    return types


def project_typestore(msg_dir: Path | None = None) -> Typestore:
    """Jazzy typestore with the ``fost_msgs`` types registered.

    Parameters
    ----------
    msg_dir : Path, optional
        Where the ``fost_msgs`` ``.msg`` files are; default :func:`fost_msgs_dir`.

    """
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(message_types_from_dir(msg_dir or fost_msgs_dir(), 'fost_msgs'))
    return store
