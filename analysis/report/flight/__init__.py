"""The report's flight-control part (dissertation ch. 4)."""
