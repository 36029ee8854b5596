"""Pictures (PNG) of the world, the map and the plans, drawn with matplotlib."""
