"""motionkit.t2m."""
