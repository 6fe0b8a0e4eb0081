"""External monitoring of the running graph and its bags (pure Python).

- :mod:`~hga_pointing.monitoring.channels`: which topics the Foxglove bridge
  relays (allow/deny filter, offered-QoS matching, schema lookup), and the
  loopback-only bind rule.
- :mod:`~hga_pointing.monitoring.playback`: a recorded bag as a stream of
  channels and messages, and the pacing of its playback.
- :mod:`~hga_pointing.monitoring.ws_client`: a minimal Foxglove WebSocket
  protocol client (tests and console tools).
- :mod:`~hga_pointing.monitoring.health`: per-input rate and last-sample age
  for ``/diagnostics``.
- :mod:`~hga_pointing.monitoring.live_line`: the one-line live summary that
  ``hga-monitor`` prints.

No module here imports rclpy; the ROS shells are
:mod:`hga_pointing.nodes.foxglove_bridge` and :mod:`hga_pointing.cli.monitor`.
"""
