"""Visualisation of a running graph: the Foxglove live view (foxglove_node) and its scene."""
