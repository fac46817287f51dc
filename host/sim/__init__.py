"""rins.sim."""
