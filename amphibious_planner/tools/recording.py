"""
Record a run to an MCAP file that Foxglove and ``ros2 bag`` (MCAP storage) open.

Each topic is subscribed raw (the CDR bytes as the middleware delivers them, no decode)
and written with its message definition as a ``ros2msg`` schema: the type's ``.msg``
text followed by every type it uses, each after a line of 80 ``=`` and ``MSG: pkg/Type``,
as rosbag2 writes them.  The ``.msg`` files come from the message packages' ``share/``
folders (the ament index, or the interpreter's prefix for the PyPI wheels).  Log and
publish times are the receive time on the wall clock, ns, as ``ros2 bag record`` stamps
them without ``--use-sim-time``.  Needs the ``mcap`` package (PyPI).
"""

import os
import re
import sys
import time
from typing import Dict, List, Optional, Tuple

PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
              'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
_RULE = '=' * 80


class RecordingError(RuntimeError):
    """The recording cannot be made (a missing package or message definition)."""


def _msg_file(package: str, name: str) -> str:
    roots = []
    try:
        from ament_index_python.packages import get_package_share_directory
        roots.append(get_package_share_directory(package))
    except Exception:  # noqa: B902 - not in the ament index: look under the prefix
        pass
    roots.append(os.path.join(sys.prefix, 'share', package))
    for root in roots:
        path = os.path.join(root, 'msg', name + '.msg')
        if os.path.isfile(path):
            return path
    raise RecordingError(f'no message definition for {package}/{name} (looked in '
                         f'{", ".join(roots)})')


def _field_types(text: str, package: str) -> List[str]:
    """Return the complex types ('pkg/Type') the fields of one .msg text use."""
    out = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        kind = line.split()[0]
        if '=' in line.split(None, 1)[-1] and kind in PRIMITIVES:
            continue                                    # a constant
        base = re.sub(r'\[.*\]$', '', kind)
        base = re.sub(r'<=\d+$', '', base)
        if base in PRIMITIVES:
            continue
        if base == 'Header':
            base = 'std_msgs/Header'
        out.append(base if '/' in base else f'{package}/{base}')
    return out


def message_definition(type_name: str) -> str:
    """
    Return the ``ros2msg`` schema text of ``pkg/msg/Type`` (or ``pkg/Type``).

    :raises RecordingError: when a definition it needs is not installed.
    """
    package, _, name = type_name.replace('/msg/', '/').partition('/')
    with open(_msg_file(package, name), encoding='utf-8') as f:
        main = f.read()
    seen, order, todo = set(), [], _field_types(main, package)
    while todo:
        dep = todo.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        pkg, _, typ = dep.partition('/')
        with open(_msg_file(pkg, typ), encoding='utf-8') as f:
            text = f.read()
        order.append((dep, text))
        todo.extend(_field_types(text, pkg))
    parts = [main.rstrip('\n')]
    for dep, text in order:
        parts += [_RULE, f'MSG: {dep}', text.rstrip('\n')]
    return '\n'.join(parts) + '\n'


def type_name(msg_type) -> str:
    """Return 'pkg/msg/Type' of a generated message class."""
    module = msg_type.__module__.split('.')
    return f'{module[0]}/msg/{msg_type.__name__}'


class Recorder:
    """
    Write raw subscriptions of ``node`` to one MCAP file.

    :param topics: (topic name as given to rclpy, message class, QoS profile) each; the
        channel is the resolved (absolute) name.
    """

    def __init__(self, node, path: str, topics: List[Tuple[str, type, object]],
                 definitions: Optional[Dict[type, str]] = None):
        try:
            from mcap.writer import Writer
        except ImportError:
            raise RecordingError("recording needs the 'mcap' package: pip install mcap "
                                 "(the 'record' extra)") from None
        if definitions is None:
            definitions = topic_definitions(topics)
        self._file = open(path, 'wb')
        self._writer = Writer(self._file)
        self._writer.start(profile='ros2', library='amphibious_planner')
        schemas: Dict[type, int] = {}
        self.counts: Dict[str, int] = {}
        self._subs = []
        for topic, msg_type, qos in topics:
            if msg_type not in schemas:
                schemas[msg_type] = self._writer.register_schema(
                    name=type_name(msg_type), encoding='ros2msg',
                    data=definitions[msg_type].encode())
            resolved = node.resolve_topic_name(topic)
            channel = self._writer.register_channel(
                topic=resolved, message_encoding='cdr', schema_id=schemas[msg_type],
                metadata={'offered_qos_profiles': '[]'})   # the profile's required key
            self.counts[resolved] = 0
            self._subs.append(node.create_subscription(
                msg_type, topic, self._callback(channel, resolved), qos, raw=True))
        self._sequence = 0

    def _callback(self, channel: int, topic: str):
        def write(data: bytes) -> None:
            if self._writer is None:
                return
            now = time.time_ns()
            self._sequence += 1
            self._writer.add_message(channel_id=channel, log_time=now, data=bytes(data),
                                     publish_time=now, sequence=self._sequence)
            self.counts[topic] += 1
        return write

    def close(self) -> Optional[Dict[str, int]]:
        """Finish the file; return the message count per topic."""
        if self._writer is None:
            return None
        self._writer.finish()
        self._writer = None
        self._file.close()
        return dict(self.counts)


def topic_definitions(topics: List[Tuple[str, type, object]]) -> Dict[type, str]:
    """
    Return the message definition of every type in ``topics``.

    :raises RecordingError: a definition that cannot be found (before anything runs).
    """
    return {t: message_definition(type_name(t)) for _, t, _ in topics}


def run_topics(with_simulator: bool):
    """
    Return the topics of a bring-up: (name, type, QoS) for :class:`Recorder`.

    The simulator's clock is ``/clock``: in a namespaced bring-up the recording node's
    remap (:func:`bringup.namespace_arguments`) takes it to the robot's own.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry, Path
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import FluidPressure, LaserScan, PointCloud2
    from std_msgs.msg import String
    from visualization_msgs.msg import MarkerArray
    from ..nodes import diagnostics, qos
    reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    topics = [('odom', Odometry, qos.SENSOR), ('cmd_vel', Twist, reliable),
              ('scan', LaserScan, qos.SENSOR), ('obstacles', PointCloud2, qos.SENSOR),
              ('pressure', FluidPressure, qos.SENSOR), ('medium', String, qos.LATCHED),
              ('planner/status', String, reliable), ('planner/plan', Path, reliable),
              ('planner/markers', MarkerArray, reliable),
              (diagnostics.TOPIC, DiagnosticArray, reliable)]
    if with_simulator:
        topics += [('fish_sim/ground_truth', Odometry, reliable),
                   ('/clock', Clock, qos.SENSOR)]
    return topics


__all__ = ['message_definition', 'Recorder', 'RecordingError', 'run_topics',
           'topic_definitions', 'type_name']
