"""VAD: vectorized scene representation for end-to-end driving, with a hard-constraint safety filter."""
