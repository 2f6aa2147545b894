"""Report sections of the accelerometer array (ch. 2.2, 3.3, 3.4)."""
