"""Device interfaces and the real rig's drivers."""
