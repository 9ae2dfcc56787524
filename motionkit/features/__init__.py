"""motionkit.features."""
