"""The node runtime every process of a run stands on: Zenoh settings, nodes, publishers, latched messages, journals."""
