"""The node runtime every process of a run stands on: nodes, publishers, the send gate, journals."""
