"""Scenario files: the YAML case and its one mapping onto the nodes' parameters."""
