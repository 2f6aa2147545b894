"""Mathematics of the ocellar sensor and its stages (no I/O, no plotting)."""
