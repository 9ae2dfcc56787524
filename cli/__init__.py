"""The motionkit command-line application (installed as ``motionkit_cli``)."""
