"""ropewind.winding."""
