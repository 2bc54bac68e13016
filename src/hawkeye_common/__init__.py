"""Small shared layer: config dataclasses, ROS parameter declaration, message conversion, topics, lockstep join,
node main, DDS settings."""
