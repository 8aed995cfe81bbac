"""
``environment_detector``: pressure -> medium (land / water / unknown).

Subscribes ``pressure`` (sensor_msgs/FluidPressure, Pa, best effort); publishes ``medium``
(std_msgs/String, reliable + transient local, depth 1: latched) on every decision change
and at start (``unknown``), and ``diagnostics``.  All logic is
:class:`amphibious_planner.core.medium_detector.MediumDetector`; the atmospheric pressure
is a parameter (101325 Pa by default; set it to your site's pressure).  A stale sensor
keeps the last medium and raises a WARN in diagnostics.
"""

import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import FluidPressure
from std_msgs.msg import String

from . import diagnostics, qos
from .entry import run
from .ros_parameters import declare, snapshot
from ..core.config import detector_params
from ..core.medium_detector import (DetectorParams, MediumDetector, PRESSURE_RANGE_PA,
                                    UNKNOWN)
from ..core.parameters import DETECTOR_NODE_SPECS, DETECTOR_SPECS, resolve

NODE_SPECS = DETECTOR_SPECS + DETECTOR_NODE_SPECS


class EnvironmentDetector(Node):
    """Thin wrapper: cache readings, decide with the core detector, publish latched."""

    def __init__(self, **kwargs):
        super().__init__('environment_detector', **kwargs)
        declare(self, NODE_SPECS)
        self._detector = MediumDetector(detector_params(snapshot(self, DETECTOR_SPECS)))
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self._pub = self.create_publisher(String, 'medium', qos.LATCHED)
        self._diag = self.create_publisher(DiagnosticArray, diagnostics.TOPIC, 10)
        self.create_subscription(FluidPressure, 'pressure', self._on_pressure, qos.SENSOR)
        self._last_rx = None
        self._last_rx_steady = None
        self._last_pressure = float('nan')
        self.rejected = 0
        self._published = None
        self._publish(UNKNOWN)
        rate = self.get_parameter('diagnostics_rate').value
        # on the steady clock: a stalled /clock must not silence the staleness warning
        self.create_timer(1.0 / rate, self._on_timer,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    # ------------------------------------------------------------------ parameters
    def _validate(self, params) -> SetParametersResult:
        values = snapshot(self, DETECTOR_SPECS)
        values.update({p.name: p.value for p in params if p.name in values})
        try:
            problem = DetectorParams(**resolve(DETECTOR_SPECS, values, 'parameters')).problems()
        except ValueError as e:
            problem = str(e)
        return SetParametersResult(successful=problem is None, reason=problem or '')

    def _apply(self, params) -> None:
        if any(p.name in {s.name for s in DETECTOR_SPECS} for p in params):
            self._detector.retune(detector_params(snapshot(self, DETECTOR_SPECS)))

    # ------------------------------------------------------------------ callbacks
    def _on_pressure(self, msg: FluidPressure) -> None:
        p = float(msg.fluid_pressure)
        lo, hi = PRESSURE_RANGE_PA
        if not (math.isfinite(p) and lo <= p <= hi):
            self.rejected += 1
            self.get_logger().warning(f'rejected pressure reading {p!r} Pa (outside '
                                      f'{lo:g}..{hi:g} Pa)', throttle_duration_sec=1.0)
            return
        now = self.get_clock().now().nanoseconds * 1e-9
        self._last_rx = now
        self._last_rx_steady = time.monotonic()
        self._last_pressure = p
        medium = self._detector.update(p, now)
        if medium != self._published:
            self._publish(medium)

    def _publish(self, medium: str) -> None:
        self._published = medium
        self._pub.publish(String(data=medium))
        self.get_logger().info(f'medium: {medium}')

    def _on_timer(self) -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        timeout = self.get_parameter('stale_timeout').value
        # the age by the node clock or by the steady clock, whichever is older (a clock
        # that went back makes the reading stale too)
        age = None if self._last_rx is None else now - self._last_rx
        if age is not None and age >= 0.0:
            age = max(age, time.monotonic() - self._last_rx_steady)
        st = DiagnosticStatus(name=f'{self.get_fully_qualified_name()}: medium',
                              hardware_id='pressure')
        if age is None or age > timeout or age < 0.0:
            st.level = DiagnosticStatus.WARN
            st.message = ('no pressure reading yet' if age is None else
                          f'pressure stale ({age:.2f} s), keeping {self._detector.medium}')
            if age is not None:
                self.get_logger().warning(st.message, throttle_duration_sec=5.0)
        else:
            st.level = DiagnosticStatus.OK
            st.message = self._detector.medium
        depth = self._detector.depth
        st.values = [KeyValue(key='medium', value=self._detector.medium),
                     KeyValue(key='depth_m', value='nan' if depth is None else f'{depth:.3f}'),
                     KeyValue(key='pressure_pa', value=f'{self._last_pressure:.1f}'),
                     KeyValue(key='switches', value=str(self._detector.switches)),
                     KeyValue(key='rejected_messages', value=str(self.rejected))]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag.publish(arr)


def main(args=None) -> None:
    """Entry point of ``ros2 run amphibious_planner environment_detector``."""
    run(EnvironmentDetector, args)


if __name__ == '__main__':
    main()
