"""The node runtime every process of a run stands on: Zenoh settings, nodes, publishers, the send gate, latched messages, journals."""
