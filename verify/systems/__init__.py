"""The systems: the agent model and its files, the graph and its files and validation, the two
protocols' closed loops."""
