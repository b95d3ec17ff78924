"""Topic names, QoS, frames and message <-> core conversions for SANGO.

The one place where the graph's wire format is defined: ``names`` (topics, services,
frames), ``qos`` (profiles as plain data), and one module per message kind (``scan``,
``odom``, ``grid_map``, ``obstacles``, ``groups``, ``markers``, ``commands``, ``episode``),
each with ``*_to_msg`` / ``*_from_msg``; decoders raise :class:`MessageError` with the
reason. ``parameters`` declares ROS parameters from config dataclasses. Nothing here imports
rclpy (``qos.to_profile`` does, lazily, for the nodes).
"""

from .errors import MessageError

__all__ = ["MessageError"]
