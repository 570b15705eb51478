"""The embedded procedural world: floor plans, the pose grid and the renderer."""
