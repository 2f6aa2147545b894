"""Running SPICE, comparing it with bioflight.models, and writing the report."""
