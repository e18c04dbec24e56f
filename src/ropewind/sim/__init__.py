"""ropewind.sim."""
