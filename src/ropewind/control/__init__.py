"""ropewind.control."""
