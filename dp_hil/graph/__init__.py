"""The node graph as OS processes: launcher and lifecycle bring-up."""
