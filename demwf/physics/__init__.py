"""Physics in closed form, no I/O: contact laws, stability limits, contact geometry, the model economy."""
