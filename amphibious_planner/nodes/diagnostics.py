"""
Where diagnostics go, and whose they are.

Every node publishes its ``diagnostic_msgs/DiagnosticArray`` on the absolute
``/diagnostics`` (where an aggregator listens, whatever the robot's namespace), one status
per node named ``<fully qualified node name>: <what>``, e.g. ``/fish1/planner: planner``.
A listener that follows one robot keeps the statuses of its namespace only.
"""

TOPIC = '/diagnostics'


def namespace_of(status_name: str) -> str:
    """Return the namespace of the node that wrote a status: '/fish1', or '' for the root."""
    node = status_name.split(': ', 1)[0]
    return node.rsplit('/', 1)[0] if '/' in node else ''


def in_namespace(status_name: str, namespace: str) -> bool:
    """Tell whether a status comes from a node directly in ``namespace`` ('' or '/' root)."""
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    return namespace_of(status_name) == ns


__all__ = ['in_namespace', 'namespace_of', 'TOPIC']
