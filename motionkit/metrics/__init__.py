"""motionkit.metrics."""
