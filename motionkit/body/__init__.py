"""motionkit.body."""
