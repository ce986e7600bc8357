"""Independent references the physics tests compare the map with."""
