"""ropewind.frames."""
