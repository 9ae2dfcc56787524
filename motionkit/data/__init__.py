"""motionkit.data."""
