"""ropewind.robot."""
