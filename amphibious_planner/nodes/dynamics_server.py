"""
``dynamics_server``: per-medium dynamic limits and the blended active set, as parameters.

Holds ``land.*`` and ``water.*`` (paper Table 1 plus the accelerations of docs/paper.md, from
``config/dynamics.yaml``) and the set in force, ``active.*`` (with ``active.medium`` and
``active.blend_progress``).  On a ``medium`` change the active set moves linearly to the
new medium's set over ``transition_steps`` control periods
(:class:`amphibious_planner.core.dynamics.LimitBlender`); every change is an ordinary
parameter change, so other nodes follow it through ``/parameter_events`` and
``ros2 param get /dynamics_server active.max_speed`` works.  Sets that are invalid as a
whole (max < min, negative limits, a speed without the acceleration to reach it) are
rejected with a reason and the previous set is kept.  A ``medium`` message that is none of
land / water / unknown is rejected (logged, counted in ``diagnostics``).
"""

from typing import Dict, List

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String

from . import diagnostics, qos
from .entry import run
from .ros_parameters import declare, snapshot
from ..core.config import medium_limits
from ..core.dynamics import DynamicLimits, LimitBlender, MEDIA
from ..core.parameters import (ACTIVE_SPECS, DYNAMICS_NODE_SPECS, DYNAMICS_SPECS,
                               LIMIT_FIELDS)

NODE_SPECS = DYNAMICS_SPECS + ACTIVE_SPECS + DYNAMICS_NODE_SPECS
_ACTIVE = {s.name for s in ACTIVE_SPECS}
_SETS = {s.name for s in DYNAMICS_SPECS}


class DynamicsServer(Node):
    """Thin wrapper around :class:`LimitBlender`; the parameters are the interface."""

    def __init__(self, **kwargs):
        super().__init__('dynamics_server', **kwargs)
        declare(self, NODE_SPECS)
        self._internal = False
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        values = snapshot(self, DYNAMICS_SPECS)
        problem = self._problems(values)
        if problem:
            raise SystemExit(f'dynamics_server: invalid parameters: {problem}')
        self._blender = LimitBlender(medium_limits(values), values['transition_steps'])
        self._medium = 'unknown'
        self.rejected = 0
        self._diag = self.create_publisher(DiagnosticArray, diagnostics.TOPIC, 10)
        self._publish_active()
        self.create_subscription(String, 'medium', self._on_medium, qos.LATCHED)
        self.create_timer(1.0 / self.get_parameter('control_rate').value, self._on_timer)
        self.create_timer(1.0, self._on_diagnostics)

    # ------------------------------------------------------------------ parameters
    @staticmethod
    def _problems(values: Dict) -> str:
        for m in MEDIA:
            problem = DynamicLimits.from_mapping(values, m + '.').problems()
            if problem:
                return f'{m}: {problem}'
        return ''

    def _validate(self, params: List[Parameter]) -> SetParametersResult:
        names = {p.name for p in params}
        if names & _ACTIVE and not self._internal:
            return SetParametersResult(successful=False,
                                       reason='active.* is set by the server; change land.* '
                                              'or water.* instead')
        if names & _SETS:
            values = snapshot(self, DYNAMICS_SPECS)
            values.update({p.name: p.value for p in params if p.name in _SETS})
            problem = self._problems(values)
            if problem:
                return SetParametersResult(successful=False, reason=problem)
        return SetParametersResult(successful=True)

    def _apply(self, params: List[Parameter]) -> None:
        if any(p.name in _SETS for p in params):
            values = snapshot(self, DYNAMICS_SPECS)
            self._blender.set_limits(medium_limits(values), values['transition_steps'])
            self.get_logger().info('limit sets changed; blending to the new set')

    # ------------------------------------------------------------------ loop
    def _on_medium(self, msg: String) -> None:
        medium = msg.data
        if medium not in MEDIA:
            if medium != 'unknown':
                self.rejected += 1
                self.get_logger().warning(f'rejected medium {medium[:40]!r}',
                                          throttle_duration_sec=1.0)
            return              # 'unknown' keeps the current set
        if self._medium == 'unknown':
            # First decision: nothing was moving yet, take the set at once.
            values = snapshot(self, DYNAMICS_SPECS)
            self._blender = LimitBlender(medium_limits(values), values['transition_steps'],
                                         initial_medium=medium)
        elif self._blender.set_medium(medium):
            self.get_logger().info(f'medium {self._medium} -> {medium}: blending over '
                                   f'{self.get_parameter("transition_steps").value} steps')
        self._medium = medium
        self._publish_active()

    def _on_timer(self) -> None:
        if self._blender.blending:
            self._blender.step()
            self._publish_active()

    def _on_diagnostics(self) -> None:
        active = self._blender.active
        st = DiagnosticStatus(name=f'{self.get_fully_qualified_name()}: limits',
                              hardware_id='dynamics', level=DiagnosticStatus.OK,
                              message=f'{self._medium} (blend {self._blender.progress:.2f})')
        st.values = [KeyValue(key='medium', value=self._medium),
                     KeyValue(key='blend_progress', value=f'{self._blender.progress:.3f}'),
                     KeyValue(key='rejected_messages', value=str(self.rejected))] + \
            [KeyValue(key=f'active_{k}', value=f'{getattr(active, k):.4f}')
             for k in LIMIT_FIELDS]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag.publish(arr)

    def _publish_active(self) -> None:
        active = self._blender.active
        params = [Parameter('active.' + k, Parameter.Type.DOUBLE, float(getattr(active, k)))
                  for k in LIMIT_FIELDS]
        params.append(Parameter('active.medium', Parameter.Type.STRING,
                                self._blender.target_medium if self._medium != 'unknown'
                                else 'unknown'))
        params.append(Parameter('active.blend_progress', Parameter.Type.DOUBLE,
                                float(self._blender.progress)))
        self._internal = True
        try:
            # Atomically: one parameter event, so no follower ever sees half a set.
            self.set_parameters_atomically(params)
        finally:
            self._internal = False


def main(args=None) -> None:
    """Entry point of ``ros2 run amphibious_planner dynamics_server``."""
    run(DynamicsServer, args)


if __name__ == '__main__':
    main()
