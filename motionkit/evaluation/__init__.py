"""motionkit.evaluation."""
