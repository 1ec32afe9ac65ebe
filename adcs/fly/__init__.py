"""Flying a scenario: build (every model's from_config, a batch of members) -> the frame-loop
kernel (simulation) -> records -> signals (run); long runs in segments (segments, stream)."""
