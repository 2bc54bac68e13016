"""Launcher, evaluator, metrics, rosbag2/MCAP recording."""
