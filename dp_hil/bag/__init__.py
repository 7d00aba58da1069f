"""Bags: rosbag2 MCAP writer, reader and repair; the recorder node; replay."""
