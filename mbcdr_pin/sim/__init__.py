"""The simulation: the plant (its own model data), sensors, the loop, scenarios, Result."""
