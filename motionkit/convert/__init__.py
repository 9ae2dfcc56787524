"""motionkit.convert."""
