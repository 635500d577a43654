"""Studies that run many simulations: the patient sweep."""
