"""ropewind.path."""
