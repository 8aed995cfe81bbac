"""
bringup --record: an MCAP file with every topic of the run, decodable on every channel.

The run is namespaced, so the recording is shown to take the robot's own topics and its
own simulated clock (``/fish7/clock``); ``/diagnostics`` is shared by every robot.
"""

import json
import subprocess

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from ros_harness import executable, fresh_domain, ros_env

NS = '/fish7'
TOPICS = {f'{NS}/{name}': kind for name, kind in (
    ('odom', 'nav_msgs/msg/Odometry'), ('cmd_vel', 'geometry_msgs/msg/Twist'),
    ('scan', 'sensor_msgs/msg/LaserScan'), ('obstacles', 'sensor_msgs/msg/PointCloud2'),
    ('pressure', 'sensor_msgs/msg/FluidPressure'), ('medium', 'std_msgs/msg/String'),
    ('planner/status', 'std_msgs/msg/String'), ('planner/plan', 'nav_msgs/msg/Path'),
    ('planner/markers', 'visualization_msgs/msg/MarkerArray'),
    ('fish_sim/ground_truth', 'nav_msgs/msg/Odometry'),
    ('clock', 'rosgraph_msgs/msg/Clock'))}
TOPICS['/diagnostics'] = 'diagnostic_msgs/msg/DiagnosticArray'


def test_a_recorded_run_decodes_on_every_channel(tmp_path):
    path = tmp_path / 'run.mcap'
    out = subprocess.run([executable('bringup'), '--real-time-factor', '4', '--timeout', '12',
                          '--namespace', NS, '--record', str(path), '--json'],
                         capture_output=True, text=True, env=ros_env(fresh_domain()),
                         timeout=120)
    assert out.returncode == 0, out.stderr[-3000:]
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    counts = summary['recording']['messages']
    assert set(counts) == set(TOPICS) and all(n > 0 for n in counts.values()), counts
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        info = reader.get_summary()
        assert {c.topic: info.schemas[c.schema_id].name for c in info.channels.values()} == \
            TOPICS
        assert all(c.message_encoding == 'cdr' and 'offered_qos_profiles' in c.metadata
                   for c in info.channels.values())
        assert info.statistics.message_count == sum(counts.values())
        decoded, clock, media = {}, [], []
        for schema, channel, message, msg in reader.iter_decoded_messages():
            decoded[channel.topic] = decoded.get(channel.topic, 0) + 1
            if channel.topic == f'{NS}/clock':
                clock.append(msg.clock.sec + 1e-9 * msg.clock.nanosec)
            elif channel.topic == f'{NS}/medium':
                media.append(msg.data)
            elif channel.topic == f'{NS}/odom':
                assert msg.header.frame_id == 'odom' and msg.child_frame_id == 'base_link'
            elif channel.topic == f'{NS}/scan':
                assert msg.header.frame_id == 'lidar_link' and len(msg.ranges) == 720
    assert decoded == counts
    assert clock == sorted(clock) and clock[-1] > 10.0      # simulated seconds, in order
    assert media[-1] == 'land'
    bad = subprocess.run([executable('bringup'), '--record', str(tmp_path / 'no' / 'x.mcap')],
                         capture_output=True, text=True, env=ros_env(fresh_domain()),
                         timeout=60)
    assert bad.returncode == 2 and 'does not exist' in bad.stderr
