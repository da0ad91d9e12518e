"""Bags: the project's type store and a rosbag2-layout MCAP writer with splits (ROS-free, rosbags + mcap)."""
