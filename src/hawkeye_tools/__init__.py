"""ROS tooling: the launcher and its in-process mode, the `hawkeye` command, the recorder and the bag verbs."""
