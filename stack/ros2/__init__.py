"""ROS 2 over DDS without a ROS installation: message types, the fast CDR path, QoS profiles, the Cyclone
configuration and a small participant (:class:`Ros2Node`)."""
